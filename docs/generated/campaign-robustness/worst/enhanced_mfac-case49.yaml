# Case 49 of a campaign (enhanced_mfac), re-runnable: hilrig sim enhanced_mfac-case49.yaml
name: enhanced_mfac-case49
duration: 60.0
sample_time: 0.01
controller: enhanced_mfac-case49.controller.yaml
plant:
  k1: -1.1343954391373636
  k2: -3.479768442798025
  k3: 54.94107949829757
  k4: 10.461096601526648
  k5: -0.16487886865266224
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
    noise_std: 0.02824505716347793
    bias: -0.03068429817234064
servo:
  delay_samples: 2
