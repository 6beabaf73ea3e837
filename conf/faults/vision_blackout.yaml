# Vision blackout (fog, glare): black frames from 10 s to 15 s.
name: vision_blackout
vision:
  blackout_s: [[10.0, 15.0]]
  mode: black
