%YAML:1.0
 t: t
 :