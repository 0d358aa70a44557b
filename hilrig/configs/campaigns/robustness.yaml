# Every controller over the platform's uncertainty, as issue 13 asks: k1..k5 each drawn
# within +-20 % of the identified value (uniform), the gyro's noise and bias, 0-2 samples
# of extra servo delay, and one of two disturbances, on the paper scenario (60 s, 100 Hz).
# 2000 draws, shared by the four controllers: 8000 offline cases. The time it takes on a
# 2-core machine, and what it found, are in docs/campaigns.md.
name: robustness
scenario: paper_fig4
controllers: [enhanced_mfac, baseline_mfac, cfdl_mfac, pid]
samples: 2000
seed: 13
vary:
  scenario.plant.k1: {dist: uniform, low: -1.656, high: -1.104}
  scenario.plant.k2: {dist: uniform, low: -3.996, high: -2.664}
  scenario.plant.k3: {dist: uniform, low: 50.472, high: 75.708}
  scenario.plant.k4: {dist: uniform, low: 9.32, high: 13.98}
  scenario.plant.k5: {dist: uniform, low: -0.168, high: -0.112}
  scenario.sensors.gyro.noise_std: {dist: uniform, low: 0.0, high: 0.1}   # deg/s
  scenario.sensors.gyro.bias: {dist: uniform, low: -0.5, high: 0.5}       # deg/s
  scenario.servo.delay_samples: {dist: int, low: 0, high: 2}
  scenario.disturbance:
    dist: choice
    values:
      - [{type: paper_eq25, t_on: 10.0}]                                    # the paper's (25)
      - [{type: sine_sum, t_on: 10.0, terms: [{amplitude: 8.0, freq_hz: 0.3}, {amplitude: 3.0, freq_hz: 1.7}]}]
