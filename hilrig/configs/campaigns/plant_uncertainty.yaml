# The paper scenario over the plant's uncertainty: k3 (the servo's gain on the yaw
# acceleration) and k4 drawn around the identified values, and 0-2 samples of extra servo
# delay, for the enhanced MFAC and the [17] baseline on the same draws.
name: plant_uncertainty
scenario: paper_fig4
controllers: [enhanced_mfac, baseline_mfac]
samples: 50
seed: 1
vary:
  scenario.plant.k3: {dist: normal, mean: 63.09, std: 6.0}
  scenario.plant.k4: {dist: lognormal, median: 11.65, sigma: 0.1}
  scenario.servo.delay_samples: {dist: int, low: 0, high: 2}
