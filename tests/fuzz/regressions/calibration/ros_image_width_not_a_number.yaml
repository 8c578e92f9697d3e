image_width: abc
image_height: 480
camera_matrix:
  data: [1,0,0,0,1,0,0,0,1]
