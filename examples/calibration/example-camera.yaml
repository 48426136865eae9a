# camera intrinsics (pixels); OpenCV distortion k1 k2 p1 p2 k3
camera_matrix:
- - 1400.0
  - 0.0
  - 952.5
- - 0.0
  - 1400.0
  - 544.25
- - 0.0
  - 0.0
  - 1.0
dist_coeffs:
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
image_width: 1920
image_height: 1080
notes: 'example: the synthetic 1920x1080 camera of the tests; calibrate your own'
