# Sigmas from datasheet figures, each quoted in an accuracy measure of thesis Table 3 and
# converted to a per-axis RMS sigma. GPS uses the gps group (service class, accuracy unit).
source: manufacturer
