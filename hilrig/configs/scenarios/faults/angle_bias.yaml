# A 2 deg bias step on the yaw angle for 2 s: the step disagrees with the gyro's integral.
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_angle_bias
description: "A 2 deg bias step on the yaw angle for 2 s: its step disagrees with the gyro."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: bias, target: yaw_angle, start: 3.0, duration: 2.0, value: 2.0, expect: {detected: true, within_periods: 1, reaction: hold}}
