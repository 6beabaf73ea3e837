# Sigma of each sensor = std of its error against ground truth, the sensor run alone (thesis 3.4, 4.3, 5.1).
source: ground_truth
