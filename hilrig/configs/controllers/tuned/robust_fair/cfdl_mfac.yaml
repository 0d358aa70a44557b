# cfdl_mfac tuned by `hilrig tune` (robust_fair): 30 trials, objective rmse_after_10s_deg on the 0.95 quantile over ../campaigns/robustness.yaml;
# 31.16 deg at its default, 11.98 deg tuned.
type: cfdl_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 2.8220345220990284
eta: 0.15462614015891044
mu: 0.7013455076937285
rho: 0.8290582835397708
lam: 3.329077763573475
reset_threshold: 1.0e-05
ppd_initial: 1.0
rate_bound: 0.2
