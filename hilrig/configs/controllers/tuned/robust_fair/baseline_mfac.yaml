# baseline_mfac tuned by `hilrig tune` (robust_fair): 30 trials, objective rmse_after_10s_deg on the 0.95 quantile over ../campaigns/robustness.yaml;
# 16.07 deg at its default, 11.84 deg tuned.
type: baseline_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 2.541647429625244
observer_gain: 0.9059973133252738
mu: 0.1
estimator_gain: 0.23218379737614697
alpha: 186.70769801225666
rate_bound: 0.2
reset_threshold: 1.0e-10
ppd_initial: 10.0
