# Supplement to detection_crack.yaml (docs/diagnosis.md, "Detection against severity"): the
# 200-case crack study found nearly every crack from a/D 0.05 up, so where does detection
# stop? Shallow cracks a/D 0.005-0.05 in element 21-22, same chain and settings.
name: detection_crack_shallow
rotor: ../two_span.yaml
solver: diagnosis
faults: [crack]
diagnosis: {settle_s: 1.5, fault_s: 4.0, noise_m: 0.5e-6, n_modes: 20, n_revs: 32, step_revs: 16}
sampling: {method: lhs, n: 80, seed: 16}
parameters:
  - {path: speed, from: 250, to: 650}
  - {path: faults.crack.depth_ratio, from: 0.005, to: 0.05}
