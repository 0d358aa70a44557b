# Case 7630 of a campaign (pid), re-runnable: hilrig sim pid-case7630.yaml
name: pid-case7630
duration: 60.0
sample_time: 0.01
controller: pid-case7630.controller.yaml
plant:
  k1: -1.2981594025997394
  k2: -3.3276577076581164
  k3: 54.262089628475074
  k4: 13.62645664947863
  k5: -0.1491556663175571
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
    noise_std: 0.04585844360721755
    bias: -0.008544597094154338
servo:
  delay_samples: 2
