"""What a calibration rig measures and what is known beforehand: the prior on the parameters
(:mod:`gough_pin.measurement.prior`) and the covariances the measurement noise gives the
constraints and the estimates (:mod:`gough_pin.measurement.covariance`), shared by design
and calibration."""
