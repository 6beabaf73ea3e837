# Peer: planar extended Kalman filter (filterpy) on the same inputs and sigmas.
# Its settings live under fusion.peer.* (schema: odofuse/pipeline/fusion_params.py).
defaults:
  - schema_ekf
  - _self_
