# Case 5692 of a campaign (cfdl_mfac), re-runnable: hilrig sim cfdl_mfac-case5692.yaml
name: cfdl_mfac-case5692
duration: 60.0
sample_time: 0.01
controller: cfdl_mfac-case5692.controller.yaml
plant:
  k1: -1.131476007126433
  k2: -3.9098933056635867
  k3: 65.99913461359083
  k4: 10.797981509787828
  k5: -0.1658038378729352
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
- type: sine_sum
  t_on: 10.0
  terms:
  - amplitude: 8.0
    freq_hz: 0.3
  - amplitude: 3.0
    freq_hz: 1.7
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
    noise_std: 0.09268344275605275
    bias: -0.4659051960514876
servo:
  delay_samples: 2
