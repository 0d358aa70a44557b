# A fair comparison of the enhanced MFAC and the [17] baseline on the paper scenario:
# the same search space over the gains they share, the same budget and the same seeded
# sampler for each, each starting from its own default (docs/paper-reproduction.md).
name: paper_fair
scenario: paper_fig4
objective: rmse_after_10s_deg
trials: 40
seed: 0
controllers:
  enhanced_mfac: &space
    estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}
    alpha: {dist: loguniform, low: 1.0, high: 2000.0}
    observer_gain: {dist: uniform, low: 0.5, high: 0.95}
    output.c: {dist: uniform, low: 0.0, high: 3.0}
  baseline_mfac: *space
