# Case 6963 of a campaign (pid), re-runnable: hilrig sim pid-case6963.yaml
name: pid-case6963
duration: 60.0
sample_time: 0.01
controller: pid-case6963.controller.yaml
plant:
  k1: -1.3534729164195647
  k2: -3.468493544892607
  k3: 55.274013610885824
  k4: 13.751489674232783
  k5: -0.14738691683538296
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
    noise_std: 0.04637993190355691
    bias: 0.0573602758713877
servo:
  delay_samples: 2
