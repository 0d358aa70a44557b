# Case 3206 of a campaign (baseline_mfac), re-runnable: hilrig sim baseline_mfac-case3206.yaml
name: baseline_mfac-case3206
duration: 60.0
sample_time: 0.01
controller: baseline_mfac-case3206.controller.yaml
plant:
  k1: -1.1324236671529766
  k2: -2.8527607929524805
  k3: 58.39712296069956
  k4: 11.24817930136598
  k5: -0.1632065367927038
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
    noise_std: 0.04218731523773272
    bias: -0.17860799916279402
servo:
  delay_samples: 2
