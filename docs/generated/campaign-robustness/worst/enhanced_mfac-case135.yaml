# Case 135 of a campaign (enhanced_mfac), re-runnable: hilrig sim enhanced_mfac-case135.yaml
name: enhanced_mfac-case135
duration: 60.0
sample_time: 0.01
controller: enhanced_mfac-case135.controller.yaml
plant:
  k1: -1.1883219524285882
  k2: -2.673424802315872
  k3: 51.467755669744065
  k4: 12.355043611181035
  k5: -0.16684154451501326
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
    noise_std: 0.031216786956820054
    bias: 0.4941510763235817
servo:
  delay_samples: 2
