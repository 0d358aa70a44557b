# A fair comparison of the four controllers on the paper scenario's nominal plant: the
# same budget and the same seeded sampler for each, each starting from its own default.
# The enhanced MFAC and the [17] baseline search the same space over the gains they
# share; the CFDL-MFAC and the PID search their own gains, over ranges about two decades
# around their defaults. The tuned configs are committed under
# configs/controllers/tuned/paper_fair/ and evaluated in docs/paper-reproduction.md.
name: paper_fair
scenario: paper_fig4
objective: rmse_after_10s_deg
trials: 40
seed: 0
controllers:
  enhanced_mfac: &mfac
    estimator_gain: {dist: loguniform, low: 0.01, high: 2.0}
    alpha: {dist: loguniform, low: 1.0, high: 2000.0}
    observer_gain: {dist: uniform, low: 0.5, high: 0.95}
    output.c: {dist: uniform, low: 0.0, high: 3.0}
  baseline_mfac: *mfac
  cfdl_mfac:
    eta: {dist: loguniform, low: 0.05, high: 2.0}
    mu: {dist: loguniform, low: 0.1, high: 10.0}
    rho: {dist: uniform, low: 0.05, high: 1.0}
    lam: {dist: loguniform, low: 0.1, high: 100.0}
    output.c: {dist: uniform, low: 0.0, high: 3.0}
  pid:
    kp: {dist: loguniform, low: 1.0, high: 50.0}
    ki: {dist: loguniform, low: 0.1, high: 50.0}
    kd: {dist: loguniform, low: 0.01, high: 5.0}
