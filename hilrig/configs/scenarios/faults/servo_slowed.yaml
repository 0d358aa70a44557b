# The servo slewing at 5 deg/s at most for 2 s while the platform turns (a reference
# step at 2.5 s): its feedback falls behind the commands.
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_servo_slowed
description: "The servo slewing at 5 deg/s at most for 2 s while the platform turns: detected."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, steps: [[2.5, 20.0]], filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: servo_slowed, start: 3.0, duration: 2.0, rate_limit: 5.0, expect: {detected: true, within_periods: 50, reaction: failsafe}}
