"""The i2c solver: options, E-step, M-step, covariance control, EM loop and policy.

Method sections 2-6; the linear-Gaussian (expert) policy is read out of the posterior.
"""
