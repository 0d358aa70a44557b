type: cfdl_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 1.0
eta: 0.5
mu: 1.0
rho: 0.5
lam: 1.0
reset_threshold: 1.0e-05
ppd_initial: 1.0
rate_bound: 0.2
