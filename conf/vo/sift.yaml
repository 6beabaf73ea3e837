# Default VO (thesis detector): SIFT, ratio test with a mutual check, P3P inside RANSAC,
# then a stereo bundle adjustment of the pose on all inliers.
detector: sift
