# Peer: unscented Kalman filter (filterpy, Merwe sigma points) on the same inputs and sigmas.
estimator: ukf
