# Case 2293 of a campaign (baseline_mfac), re-runnable: hilrig sim baseline_mfac-case2293.yaml
name: baseline_mfac-case2293
duration: 60.0
sample_time: 0.01
controller: baseline_mfac-case2293.controller.yaml
plant:
  k1: -1.1392249131214105
  k2: -3.756276388197228
  k3: 56.93948145246073
  k4: 10.496765885290818
  k5: -0.16769860046892934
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
    noise_std: 0.008396660313748873
    bias: 0.1876932077724014
servo:
  delay_samples: 2
