# cfdl_mfac tuned by `hilrig tune` (paper_fair): 40 trials, objective rmse_after_10s_deg on the nominal plant;
# 0.05903 deg at its default, 0.03245 deg tuned.
type: cfdl_mfac
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
output:
  kind: angle_plus_rate
  c: 2.7885924994773887
eta: 0.23473104471659528
mu: 0.2233870765176538
rho: 0.9321410604358669
lam: 73.18386202047155
reset_threshold: 1.0e-05
ppd_initial: 1.0
rate_bound: 0.2
