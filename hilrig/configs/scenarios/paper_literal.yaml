# The paper's experiment with the controller parameters exactly as printed, Ts = 1 s.
name: paper_literal
duration: 60.0
sample_time: 1.0
controller: paper_literal_enhanced
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0, substeps: 200}
reference:
  initial: 10.0
  steps: [[20.0, 15.0], [40.0, 25.0]]
  filter_pole: 0.8
  start: 5.0
disturbance:
  - {type: paper_eq25, t_on: 10.0}
