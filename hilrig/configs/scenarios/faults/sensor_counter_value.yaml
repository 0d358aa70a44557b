# Sensor alive counter set to 0 for 30 ms (E2E disturbance "value"): out of sequence, then REPEATED; not used.
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_sensor_counter_value
description: "Sensor alive counter set to 0 for 30 ms (E2E disturbance value): out of sequence, then REPEATED; not used."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: counter_value, target: Sensor, start: 3.0, duration: 0.03, value: 0, expect: {reaction: hold, within_periods: 1, max_release_step_deg: 0.5}}
