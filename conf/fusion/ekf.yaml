# Peer: planar extended Kalman filter (filterpy) on the same inputs and sigmas.
estimator: ekf
