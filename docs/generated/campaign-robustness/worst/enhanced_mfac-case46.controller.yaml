type: enhanced_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 1.7
observer_gain: 0.83
mu: 0.1
estimator_gain: 0.09
alpha: 660.0
rate_bound: 0.2
reset_threshold: 1.0e-10
ppd_initial: 10.0
zeta: 0.0
