name: two_span_rub_map
rotor: ../two_span.yaml
solver: harmonic_balance
faults: [rub]
harmonics: 3
stability: false
nodes: [24, 8]
parameters:
  - {path: speed, from: 300, to: 700, n: 40}
  - {path: faults.rub.clearance_m, from: 4.0e-5, to: 1.6e-4, n: 25}
