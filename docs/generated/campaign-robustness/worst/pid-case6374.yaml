# Case 6374 of a campaign (pid), re-runnable: hilrig sim pid-case6374.yaml
name: pid-case6374
duration: 60.0
sample_time: 0.01
controller: pid-case6374.controller.yaml
plant:
  k1: -1.2086205687245068
  k2: -3.0011516241936653
  k3: 57.39263943098216
  k4: 13.088319079213779
  k5: -0.14848018672619262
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
    noise_std: 0.08212718343607378
    bias: -0.48158916573492827
servo:
  delay_samples: 2
