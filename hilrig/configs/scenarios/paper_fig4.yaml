# The paper's experiment (section 4, Fig. 4): 60 s, phi(0) = 5 deg, r(0) = 0,
# phi_c = 10 / 15 / 25 deg switching at 20 s and 40 s through 0.8/(s+0.8),
# disturbance (25) from t = 10 s, run at 100 Hz with the working default controller.
name: paper_fig4
duration: 60.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference:
  initial: 10.0
  steps: [[20.0, 15.0], [40.0, 25.0]]
  filter_pole: 0.8
  start: 5.0
disturbance:
  - {type: paper_eq25, t_on: 10.0}
timing:
  deadline_s: 0.002        # the controller must answer each sensor frame within 2 ms
  watchdog_s: 0.03         # three periods without a valid command: servo holds trim
  peer_timeout_periods: 3
  policy: warn
  max_deadline_misses: 0
  max_lost_frames: 0
  max_crc_errors: 0
acceptance:
  max_rmse_after_10s_deg: 0.05
