# Case 6416 of a campaign (pid), re-runnable: hilrig sim pid-case6416.yaml
name: pid-case6416
duration: 60.0
sample_time: 0.01
controller: pid-case6416.controller.yaml
plant:
  k1: -1.2230773026484467
  k2: -2.6927324610167194
  k3: 54.52035501042149
  k4: 13.357492322029865
  k5: -0.14746971123349334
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
    noise_std: 0.03256023407353446
    bias: 0.40875495981899557
servo:
  delay_samples: 2
