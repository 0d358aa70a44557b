# enhanced_mfac tuned by `hilrig tune` (robust_fair): 30 trials, objective rmse_after_10s_deg on the 0.95 quantile over ../campaigns/robustness.yaml;
# 10.11 deg at its default, 3.594 deg tuned.
type: enhanced_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 2.6754493122123164
observer_gain: 0.5709993070209402
mu: 0.1
estimator_gain: 0.012984119977430666
alpha: 1838.6413401946215
rate_bound: 0.2
reset_threshold: 1.0e-10
ppd_initial: 10.0
zeta: 0.0
