%YAML:1.0
 s: 2
 :1