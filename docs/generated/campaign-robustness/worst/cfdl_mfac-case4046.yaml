# Case 4046 of a campaign (cfdl_mfac), re-runnable: hilrig sim cfdl_mfac-case4046.yaml
name: cfdl_mfac-case4046
duration: 60.0
sample_time: 0.01
controller: cfdl_mfac-case4046.controller.yaml
plant:
  k1: -1.1053102714027707
  k2: -3.1515357591429893
  k3: 52.450343857562814
  k4: 10.025069532733902
  k5: -0.15120090911615397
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
    noise_std: 0.09406466581963122
    bias: -0.4359303543841514
servo:
  delay_samples: 2
