%YAML:1.0
---
length_unit: mm
camera_count: 2
cameras:
   -
      name: cam00
      image_width: 640
      image_height: 480
      K: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0 ]
      distortion: !!opencv-matrix
         rows: 1
         cols: 5
         dt: d
         data: [ 0.01, -0.02, 0.0, 0.0, 0.001 ]
      R: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0 ]
      t: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ -100.0, 0.0, 500.0 ]
      reprojection_rms_px: 0.12
   -
      name: cam01
      image_width: 640
      image_height: 480
      K: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0 ]
      distortion: !!opencv-matrix
         rows: 1
         cols: 5
         dt: d
         data: [ 0.01, -0.02, 0.0, 0.0, 0.001 ]
      R: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0 ]
      t: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 100.0, 0.0, 500.0 ]
