# Case 6965 of a campaign (pid), re-runnable: hilrig sim pid-case6965.yaml
name: pid-case6965
duration: 60.0
sample_time: 0.01
controller: pid-case6965.controller.yaml
plant:
  k1: -1.1584522817278555
  k2: -3.525200514427164
  k3: 64.68736562236934
  k4: 13.836048039400424
  k5: -0.1443938069510814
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
    noise_std: 0.09379224936915032
    bias: 0.4227974945695002
servo:
  delay_samples: 2
