# Fault events as campaign dimensions: how long a loss of Sensor frames the controller
# rides through. The base scenario's one fault (a drop of Sensor frames at 3 s) gets a
# duration on either side of the 30 ms watchdog (timing.watchdog_s) and three start
# times, for the enhanced MFAC and the PID. A loss of up to 30 ms is held and released
# without a bump; a longer one latches the failsafe (a ramp to trim) until re-armed,
# and the error grows for the rest of the run.
name: sensor_loss
scenario: faults/sensor_drop_burst
controllers: [enhanced_mfac, pid]
mode: grid
vary:
  scenario.faults.0.duration: {dist: choice, values: [0.01, 0.02, 0.03, 0.04, 0.06, 0.1, 0.2]}
  scenario.faults.0.start: {dist: choice, values: [2.0, 3.0, 4.0]}
