# Peer: GTSAM factor graph (optional: pip install -e ".[gtsam]").
estimator: gtsam
