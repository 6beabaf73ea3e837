# GPS service class SBAS (thesis Table 2), quoted in accuracy_unit and converted by Table 3.
service: SBAS
accuracy_unit: RMS
sigma_m: null
simulate: null  # null: noise added to fixes that are a truth (KITTI, synthetic), none to real ones
