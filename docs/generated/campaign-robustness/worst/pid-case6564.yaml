# Case 6564 of a campaign (pid), re-runnable: hilrig sim pid-case6564.yaml
name: pid-case6564
duration: 60.0
sample_time: 0.01
controller: pid-case6564.controller.yaml
plant:
  k1: -1.3848292409597684
  k2: -3.7034939306269514
  k3: 67.02215436687575
  k4: 13.958312598608014
  k5: -0.15526157562760068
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
- type: paper_eq25
  t_on: 10.0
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
    noise_std: 0.0675882255479711
    bias: -0.3362462572019307
servo:
  delay_samples: 2
