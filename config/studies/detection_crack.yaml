# Comparator detection vs crack depth (docs/diagnosis.md, "Detection against severity"):
# a breathing crack in element 21-22 injected after a healthy start, one case per LHS point.
name: detection_crack
rotor: ../two_span.yaml
solver: diagnosis
faults: [crack]
diagnosis: {settle_s: 1.5, fault_s: 4.0, noise_m: 0.5e-6, n_modes: 20, n_revs: 32, step_revs: 16}
sampling: {method: lhs, n: 200, seed: 15}
parameters:
  - {path: speed, from: 250, to: 650}
  - {path: faults.crack.depth_ratio, from: 0.05, to: 0.5}
