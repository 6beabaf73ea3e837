# Calibrate sensor sigmas on a synthetic drive of another seed: "+1" is the drive of the next
# seed (dataset.seed + 1), rendered and run through the same upstream steps. The synthetic
# datasets choose it, so that their runs use no ground truth of the drive they score.
sequences: ["+1"]
