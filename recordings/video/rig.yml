%YAML:1.0
---
cameras:
   -
      name: cam0
      image_width: 640
      image_height: 480
      camera_matrix: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 1000., 0., 3.1950000000000000e+02, 0., 1000.,
             2.3950000000000000e+02, 0., 0., 1. ]
      distortion_coefficients: !!opencv-matrix
         rows: 5
         cols: 1
         dt: d
         data: [ 0., 0., 0., 0., 0. ]
      R: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 9.6592582628906831e-01, 0., 2.5881904510252074e-01, 0.,
             -1., 0., 2.5881904510252074e-01, 0.,
             -9.6592582628906831e-01 ]
      T: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 1600., 6.5000000000000011e+02 ]
   -
      name: cam1
      image_width: 640
      image_height: 480
      camera_matrix: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 1000., 0., 3.1950000000000000e+02, 0., 1000.,
             2.3950000000000000e+02, 0., 0., 1. ]
      distortion_coefficients: !!opencv-matrix
         rows: 5
         cols: 1
         dt: d
         data: [ 0., 0., 0., 0., 0. ]
      R: !!opencv-matrix
         rows: 3
         cols: 3
         dt: d
         data: [ 9.6592582628906831e-01, 0., -2.5881904510252074e-01, 0.,
             -1., 0., -2.5881904510252074e-01, 0.,
             -9.6592582628906831e-01 ]
      T: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 1600., 6.5000000000000011e+02 ]
