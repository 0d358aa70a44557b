# pid tuned by `hilrig tune` (robust_fair): 30 trials, objective rmse_after_10s_deg on the 0.95 quantile over ../campaigns/robustness.yaml;
# 6.356 deg at its default, 0.01649 deg tuned.
type: pid
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
kp: 4.4818326788762795
ki: 13.703835270362635
kd: 0.2675910131396019
