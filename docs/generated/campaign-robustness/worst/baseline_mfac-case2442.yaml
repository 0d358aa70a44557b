# Case 2442 of a campaign (baseline_mfac), re-runnable: hilrig sim baseline_mfac-case2442.yaml
name: baseline_mfac-case2442
duration: 60.0
sample_time: 0.01
controller: baseline_mfac-case2442.controller.yaml
plant:
  k1: -1.1097921497280523
  k2: -3.356232847508815
  k3: 57.871180481056605
  k4: 12.521931102782213
  k5: -0.15621879069541506
  omega: 1200.0
  phi0: 5.0
  r0: 0.0
reference:
  initial: 10.0
  steps:
  - - 20.0
    - 15.0
  - - 40.0
    - 25.0
  filter_pole: 0.8
  start: 5.0
disturbance:
- type: paper_eq25
  t_on: 10.0
timing:
  deadline_s: 0.002
  watchdog_s: 0.03
  peer_timeout_periods: 3
  policy: warn
  max_deadline_misses: 0
  max_lost_frames: 0
  max_crc_errors: 0
acceptance:
  max_rmse_after_10s_deg: 0.05
sensors:
  gyro:
    noise_std: 0.09903175260492342
    bias: 0.2341054203855064
servo:
  delay_samples: 2
