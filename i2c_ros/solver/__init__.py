"""The i2c solver: E-step, M-step, covariance control and the EM loop."""
