# A 20 s GPS outage (a tunnel) from 15 s to 35 s.
name: gps_outage
gps:
  outages_s: [[15.0, 35.0]]
