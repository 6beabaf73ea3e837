# The thesis's IMU recipe: attitude assumed level, bias = mean at rest minus g on z,
# v += 0.5 (a_k + a_k+1) dt, p += v dt.
bias: rest
init_source: gps
integration: thesis
level: false
bias_test_prob: null
