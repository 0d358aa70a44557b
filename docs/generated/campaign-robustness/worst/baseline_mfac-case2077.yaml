# Case 2077 of a campaign (baseline_mfac), re-runnable: hilrig sim baseline_mfac-case2077.yaml
name: baseline_mfac-case2077
duration: 60.0
sample_time: 0.01
controller: baseline_mfac-case2077.controller.yaml
plant:
  k1: -1.1410527982214398
  k2: -2.731177594896915
  k3: 59.083869424593345
  k4: 9.341225879139097
  k5: -0.15898587239252382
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
    noise_std: 0.02530733603796459
    bias: -0.08798363468667725
servo:
  delay_samples: 2
