# 5 % of GPS fixes replaced by 30 m multipath jumps.
name: gps_jumps
gps:
  jump_fraction: 0.05
  jump_m: 30.0
