# Sigma of each sensor = spread of its error against ground truth, the sensor run alone
# (thesis 3.4, 4.3, 5.1). about: zero takes it about zero (the RMS: a sensor's systematic
# error counts), mean about the error's mean (the thesis's std, experiment=thesis).
source: ground_truth
about: zero
# VO's increments over this many seconds, each error divided by sqrt(steps): the per-frame
# sigma of the white noise that grows as VO's error does over the horizon (its heading drift
# and scale error included). 0: one frame, the thesis's (experiment=thesis). Decision 0030.
vision_horizon_s: 2.0
