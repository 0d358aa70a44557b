# enhanced_mfac tuned by `hilrig tune` (paper_fair): 40 trials, objective rmse_after_10s_deg on the nominal plant;
# 0.03186 deg at its default, 0.01297 deg tuned.
type: enhanced_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 1.1068814053486056
observer_gain: 0.5598890025559591
mu: 0.1
estimator_gain: 0.12538506223495452
alpha: 5.645877275650499
rate_bound: 0.2
reset_threshold: 1.0e-10
ppd_initial: 10.0
zeta: 0.0
