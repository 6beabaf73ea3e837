# A 20 s GPS outage that fits the 30 s synthetic default drive (3 s at rest): 8 s to 28 s.
# (gps_outage's [15, 35] s window is for real drives of 45 s or more, e.g. KITTI 0020.)
name: gps_outage_synthetic
gps:
  outages_s: [[8.0, 28.0]]
