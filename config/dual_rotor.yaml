# Case B of Yao, Zhao, Xu & Wen: the dual-rotor system of an aero-engine (Fig. 3,
# Tables 3 and 4), double-frequency excitation (omega2 = 1.4 omega1), partial rub at
# node 12 over a 0-90 degree stator arc.
# Units: SI. Node numbers are the paper's (inner rotor 1-8, outer rotor 9-14).
# Lines marked ASSUMPTION fill in what the paper leaves open (see README "Paper cases").
name: dual_rotor
description: Co-rotating dual-rotor aero-engine (paper case B)

materials:
  steel:
    youngs_modulus_pa: 2.0e11   # ASSUMPTION: same steel as case A (not stated)
    density_kg_m3: 7850         # ASSUMPTION
    poisson: 0.3                # ASSUMPTION

rotors:
  - {name: inner, speed_ratio: 1.0}   # low-pressure rotor, omega1
  - {name: outer, speed_ratio: 1.4}   # high-pressure rotor, omega2 = 1.4 omega1 (paper); co-rotating (ASSUMPTION)

shafts:
  - name: inner
    rotor: inner
    first_node: 1
    z_start_m: 0.0
    material: steel
    segments:   # Table 3 (solid). The D 500 mm segments are kept as shaft elements (ASSUMPTION: no separate disks).
      - {length_m: 0.150, od_m: 0.100}   # nodes 1-2
      - {length_m: 0.100, od_m: 0.500}   # nodes 2-3
      - {length_m: 0.250, od_m: 0.100}   # nodes 3-4
      - {length_m: 1.000, od_m: 0.100}   # nodes 4-5
      - {length_m: 0.250, od_m: 0.100}   # nodes 5-6
      - {length_m: 0.100, od_m: 0.500}   # nodes 6-7
      - {length_m: 0.150, od_m: 0.100}   # nodes 7-8
  - name: outer
    rotor: outer
    first_node: 9
    # ASSUMPTION: the 1000 mm outer rotor sits over the inner rotor's long segment, so
    # node 9 is at the axial station of node 4 (z = 0.5 m) and node 14 at that of node 5.
    z_start_m: 0.5
    material: steel
    segments:   # Table 4 (hollow, inner diameter 150 mm)
      - {length_m: 0.200, od_m: 0.200, id_m: 0.150}   # nodes 9-10
      - {length_m: 0.100, od_m: 0.400, id_m: 0.150}   # nodes 10-11
      - {length_m: 0.400, od_m: 0.200, id_m: 0.150}   # nodes 11-12
      - {length_m: 0.100, od_m: 0.400, id_m: 0.150}   # nodes 12-13
      - {length_m: 0.200, od_m: 0.200, id_m: 0.150}   # nodes 13-14

bearings:
  # Paper: bearings I, II, III to ground and IV inter-shaft, 7e6 N/m each.
  # ASSUMPTION: positions not given; I at node 1 and III at node 8 (inner rotor ends),
  # II at node 9 (outer rotor, to ground), IV between outer node 14 and inner node 5.
  - {name: I, node: 1, kxx: 7.0e6, kyy: 7.0e6}
  - {name: II, node: 9, kxx: 7.0e6, kyy: 7.0e6}
  - {name: III, node: 8, kxx: 7.0e6, kyy: 7.0e6}
  - {name: IV, node: 14, node2: 5, kxx: 7.0e6, kyy: 7.0e6}

damping:
  alpha0: 0.0       # paper
  beta0: 0.001      # paper
  include_bearings: false   # ASSUMPTION: as case A, beta0 multiplies the shaft stiffness only

unbalances:
  - {node: 4, mr_kg_m: 0.02, phase_deg: 0}    # paper: inner rotor, turns at omega1
  - {node: 11, mr_kg_m: 0.05, phase_deg: 0}   # paper: outer rotor, turns at omega2

probes:
  - {name: n4_x, node: 4, angle_deg: 0}
  - {name: n4_y, node: 4, angle_deg: 90}
  - {name: n12_x, node: 12, angle_deg: 0}
  - {name: n12_y, node: 12, angle_deg: 90}

speed:
  max_rad_s: 400.0      # reference speed = inner rotor speed omega1
  default_rad_s: 100.0

faults:
  partial_rub:
    # Paper: partial rub at node 12, clearance 2e-4 m, contact only over the 0-90 degree arc.
    kind: partial_rub
    node: 12
    clearance_m: 2.0e-4
    arc_start_deg: 0.0
    arc_end_deg: 90.0
    arc_edge_deg: 5.0                  # ASSUMPTION: edges smoothed over 5 deg (docs/faults.md)
    # ASSUMPTION: not given. Case A's 1e9 N/m, against these 7e6 N/m bearings and a linear
    # orbit of ~380 um at node 12 (omega1 = 100 rad/s) in a 200 um clearance, gives no
    # bounded periodic response (harmonic balance does not converge, Newmark grows to mm:
    # dry-friction whirl); 1e6 N/m gives the bounded partial-rub response of Fig. 4.
    contact_stiffness_n_per_m: 1.0e6
    friction: 0.15                     # ASSUMPTION: not given; as case A
    radius_m: 0.100                    # ASSUMPTION: outer radius of the outer rotor at node 12
    active: false
