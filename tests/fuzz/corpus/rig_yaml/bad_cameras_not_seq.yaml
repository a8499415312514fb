%YAML:1.0
---
camera_count: 1
cameras: 3
