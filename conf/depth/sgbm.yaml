# Dense OpenCV StereoSGBM disparity (the thesis's choice); depth = fx * baseline / disparity.
method: sgbm
