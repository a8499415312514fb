camera_count: 0
cameras: []
