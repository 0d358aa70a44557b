# Case 6718 of a campaign (pid), re-runnable: hilrig sim pid-case6718.yaml
name: pid-case6718
duration: 60.0
sample_time: 0.01
controller: pid-case6718.controller.yaml
plant:
  k1: -1.3226298719376026
  k2: -3.1944305032845004
  k3: 55.80141232652934
  k4: 13.905843593229227
  k5: -0.14642921459787855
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
    noise_std: 0.042601788323661266
    bias: -0.23048188572051131
servo:
  delay_samples: 2
