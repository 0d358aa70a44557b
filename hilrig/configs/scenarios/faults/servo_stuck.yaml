# The servo stuck for 0.5 s while the platform turns (a reference step at 2.5 s): its
# feedback leaves its model's path, and the controller's guard holds until it follows again.
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_servo_stuck
description: "The servo stuck for 0.5 s while the platform turns: detected from its feedback."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, steps: [[2.5, 20.0]], filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: servo_stuck, start: 3.0, duration: 0.5, expect: {detected: true, within_periods: 20, reaction: hold}}
