# Sigmas are calibrated on the evaluated sequence itself (the thesis's way: ground-truth leakage;
# the run records it). Use calibration=other_sequences to calibrate elsewhere.
sequences: []
