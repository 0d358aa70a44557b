# Case 7938 of a campaign (pid), re-runnable: hilrig sim pid-case7938.yaml
name: pid-case7938
duration: 60.0
sample_time: 0.01
controller: pid-case7938.controller.yaml
plant:
  k1: -1.2216015477715534
  k2: -3.931652245669211
  k3: 71.94986316236071
  k4: 13.744850974937538
  k5: -0.15789625538681334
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
    noise_std: 0.08088717762020697
    bias: -0.1452545818091967
servo:
  delay_samples: 2
