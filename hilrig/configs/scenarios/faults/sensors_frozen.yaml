# Both yaw sensors frozen for 1 s, in valid frames, while the platform turns (a reference
# step at 2.5 s): the angle and the integrated rate disagree within a few periods.
# The layout of the others: a 6 s run of the paper's plant, the fault at 3 s.
name: fault_sensors_frozen
description: "Both yaw sensors frozen for 1 s while the platform turns: detected, failsafe."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, steps: [[2.5, 20.0]], filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: frozen, start: 3.0, duration: 1.0, expect: {detected: true, within_periods: 10, reaction: failsafe}}
