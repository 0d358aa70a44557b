# pid tuned by `hilrig tune` (paper_fair): 40 trials, objective rmse_after_10s_deg on the nominal plant;
# 0.008527 deg at its default, 0.008527 deg tuned.
type: pid
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
kp: 9.349
ki: 4.097
kd: 0.4826
