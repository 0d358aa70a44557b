# Case 4604 of a campaign (cfdl_mfac), re-runnable: hilrig sim cfdl_mfac-case4604.yaml
name: cfdl_mfac-case4604
duration: 60.0
sample_time: 0.01
controller: cfdl_mfac-case4604.controller.yaml
plant:
  k1: -1.1236554381070722
  k2: -3.1001394867454155
  k3: 59.72705447120955
  k4: 10.572714023715196
  k5: -0.15609331476198646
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
    noise_std: 0.03698247855210264
    bias: 0.26652820960075696
servo:
  delay_samples: 2
