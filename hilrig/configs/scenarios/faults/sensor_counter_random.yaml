# Sensor alive counter random for 50 ms (E2E disturbance "random"): a draw within the max delta passes as frames lost; the rest are not used.
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_sensor_counter_random
description: "Sensor alive counter random for 50 ms (E2E disturbance random): a draw within the max delta passes as frames lost; the rest are not used."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: counter_random, target: Sensor, start: 3.0, duration: 0.05, seed: 3, expect: {reaction: hold, within_periods: 1, max_release_step_deg: 0.5}}
