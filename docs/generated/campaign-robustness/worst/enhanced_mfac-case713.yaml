# Case 713 of a campaign (enhanced_mfac), re-runnable: hilrig sim enhanced_mfac-case713.yaml
name: enhanced_mfac-case713
duration: 60.0
sample_time: 0.01
controller: enhanced_mfac-case713.controller.yaml
plant:
  k1: -1.1773692423616693
  k2: -3.8574280806841665
  k3: 52.32424549753285
  k4: 12.882691632184704
  k5: -0.1621954411092571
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
    noise_std: 0.02312298034420427
    bias: -0.42135041194617484
servo:
  delay_samples: 2
