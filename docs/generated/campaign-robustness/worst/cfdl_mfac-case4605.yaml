# Case 4605 of a campaign (cfdl_mfac), re-runnable: hilrig sim cfdl_mfac-case4605.yaml
name: cfdl_mfac-case4605
duration: 60.0
sample_time: 0.01
controller: cfdl_mfac-case4605.controller.yaml
plant:
  k1: -1.140579239993254
  k2: -3.7658007089537837
  k3: 54.66076332372679
  k4: 11.049210180546435
  k5: -0.15781995462709517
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
    noise_std: 0.03102991906286097
    bias: 0.2940449540020823
servo:
  delay_samples: 2
