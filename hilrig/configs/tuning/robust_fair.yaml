# The same fair tuning, judged robustly: each trial runs the first 16 draws of
# configs/campaigns/robustness.yaml (k1..k5 +-20 %, gyro noise and bias, 0-2 samples of
# delay, two disturbances), and its value is the 95th percentile of the RMS error after
# 10 s over them, so no controller is fitted to the nominal plant. Same spaces, budget
# and seed for each. The tuned configs are committed under
# configs/controllers/tuned/robust_fair/.
name: robust_fair
scenario: paper_fig4
objective: rmse_after_10s_deg
campaign: ../campaigns/robustness.yaml
samples: 16
quantile: 0.95
trials: 30
seed: 0
controllers:
  enhanced_mfac: &mfac
    estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}
    alpha: {dist: loguniform, low: 1.0, high: 2000.0}
    observer_gain: {dist: uniform, low: 0.5, high: 0.95}
    output.c: {dist: uniform, low: 0.0, high: 3.0}
  baseline_mfac: *mfac
  cfdl_mfac:
    eta: {dist: loguniform, low: 0.05, high: 2.0}
    mu: {dist: loguniform, low: 0.1, high: 10.0}
    rho: {dist: uniform, low: 0.05, high: 1.0}
    lam: {dist: loguniform, low: 0.1, high: 100.0}
    output.c: {dist: uniform, low: 0.0, high: 3.0}
  pid:
    kp: {dist: loguniform, low: 1.0, high: 50.0}
    ki: {dist: loguniform, low: 0.1, high: 50.0}
    kd: {dist: loguniform, low: 0.01, high: 5.0}
