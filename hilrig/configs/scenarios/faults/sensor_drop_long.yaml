# Sensor frames lost for 200 ms, past the 30 ms hold: the controller's failsafe latches (ramp to trim).
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_sensor_drop_long
description: "Sensor frames lost for 200 ms, past the 30 ms hold: the controller's failsafe latches (ramp to trim)."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: drop, target: Sensor, start: 3.0, duration: 0.2, expect: {reaction: failsafe, within_periods: 1}}
