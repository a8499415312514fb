%YAML:1.
 t: ‡‡
-  -

