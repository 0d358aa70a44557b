# baseline_mfac tuned by `hilrig tune` (paper_fair): 40 trials, objective rmse_after_10s_deg on the nominal plant;
# 0.3321 deg at its default, 0.01526 deg tuned.
type: baseline_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 1.959720017650559
observer_gain: 0.8600667358495072
mu: 0.1
estimator_gain: 1.9194329077632768
alpha: 263.65021991885385
rate_bound: 0.2
reset_threshold: 1.0e-10
ppd_initial: 10.0
