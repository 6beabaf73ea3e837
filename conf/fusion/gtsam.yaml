# Peer: GTSAM factor graph (optional: pip install -e ".[gtsam]").
# Its settings live under fusion.gtsam.* (schema: odofuse/pipeline/fusion_params.py).
defaults:
  - schema_gtsam
  - _self_
