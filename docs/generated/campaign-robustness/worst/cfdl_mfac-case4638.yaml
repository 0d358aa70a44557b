# Case 4638 of a campaign (cfdl_mfac), re-runnable: hilrig sim cfdl_mfac-case4638.yaml
name: cfdl_mfac-case4638
duration: 60.0
sample_time: 0.01
controller: cfdl_mfac-case4638.controller.yaml
plant:
  k1: -1.1117835188423424
  k2: -3.1784848337222114
  k3: 68.96269056321313
  k4: 10.365123858009593
  k5: -0.15847284759160032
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
    noise_std: 0.015124491371593142
    bias: -0.36756042984629445
servo:
  delay_samples: 2
