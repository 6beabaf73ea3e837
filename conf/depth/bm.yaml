# Dense OpenCV StereoBM disparity (faster, more holes).
method: bm
