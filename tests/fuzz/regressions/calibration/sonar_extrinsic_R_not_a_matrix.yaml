%YAML:1.0
---
R: !!opencv-matrix
 ow  rs∆ﬂÃÙ   cols6417131e-01, -6.776image_widt