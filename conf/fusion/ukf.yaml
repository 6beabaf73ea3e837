# Peer: unscented Kalman filter (filterpy, Merwe sigma points) on the same inputs and sigmas.
# Its settings live under fusion.peer.* (schema: odofuse/pipeline/fusion_params.py).
defaults:
  - schema_ukf
  - _self_
