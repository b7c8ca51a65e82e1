# Comparator detection vs rub severity (docs/diagnosis.md, "Detection against severity"):
# the twin's chain (Craig-Bampton stepper, probe noise, order tracker, model-based
# comparator) on a rub at node 24 injected after a healthy start, one case per LHS point.
name: detection_rub
rotor: ../two_span.yaml
solver: diagnosis
faults: [rub]
diagnosis: {settle_s: 1.5, fault_s: 4.0, noise_m: 0.5e-6, n_modes: 20, n_revs: 32, step_revs: 16}
sampling: {method: lhs, n: 300, seed: 15}
parameters:
  - {path: speed, from: 380, to: 620}
  - {path: faults.rub.clearance_m, from: 4.0e-5, to: 1.3e-4}
  - {path: faults.rub.contact_stiffness_n_per_m, from: 2.0e8, to: 2.0e9, log: true}
