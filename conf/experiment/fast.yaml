# @package _global_
# The fast preset: ORB + sparse stereo VO (real time at 10 Hz on one core), default fusion.
defaults:
  - override /vo: orb
  - override /depth: sparse

experiment:
  name: fast
  description: ORB features with sparse row-matched stereo depth
