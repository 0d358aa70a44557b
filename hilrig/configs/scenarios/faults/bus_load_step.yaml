# A bus load step: low-priority frames taking 30 % of 500 kbit/s for 1 s (needs a real bus to cost anything).
# Generated layout: a 6 s lockstep-friendly run of the paper's plant, the fault at 3 s.
name: fault_bus_load_step
description: "A bus load step: low-priority frames taking 30 % of 500 kbit/s for 1 s (needs a real bus to cost anything)."
duration: 6.0
sample_time: 0.01
controller: enhanced_mfac
plant: {k1: -1.38, k2: -3.33, k3: 63.09, k4: 11.65, k5: -0.14, omega: 1200.0, phi0: 5.0, r0: 0.0}
reference: {initial: 10.0, filter_pole: 0.8, start: 0.5}
timing: {watchdog_s: 0.03}
faults:
  - {kind: bus_load, start: 3.0, duration: 1.0, load: 0.3, expect: {detected: false, reaction: none, max_error_after_deg: 0.5}}
