# Sigma of each sensor = spread of its error against ground truth, the sensor run alone
# (thesis 3.4, 4.3, 5.1). about: zero takes it about zero (the RMS: a sensor's systematic
# error counts), mean about the error's mean (the thesis's std, experiment=thesis).
source: ground_truth
about: zero
