# Case A of Yao, Zhao, Xu & Wen, "Comparison of common methods in dynamic response
# predictions of rotor systems with malfunctions": a two-span rotor joined by a membrane
# coupling, single-frequency (unbalance) excitation, full annular rub at node 24.
# Units: SI (m, kg, s, rad, N). Node numbers are the paper's (1-based).
# Lines marked ASSUMPTION fill in what the paper leaves open (see README "Paper cases").
name: two_span
description: Two-span rotor with membrane coupling (paper case A, Fig. 1, Table 1)

materials:
  steel:
    youngs_modulus_pa: 2.0e11   # paper
    density_kg_m3: 7850         # ASSUMPTION: usual steel (not stated)
    poisson: 0.3                # ASSUMPTION: usual steel (not stated)

rotors:
  - {name: main, speed_ratio: 1.0}

shafts:
  - name: two_span
    rotor: main
    first_node: 1
    material: steel
    segments:   # Table 1; segment i joins node i to node i+1 (30 nodes, 29 elements, 120 DOF)
      - {length_m: 0.080, od_m: 0.140}   # seg 1, nodes 1-2
      - {length_m: 0.080, od_m: 0.180}   # seg 2, nodes 2-3
      - {length_m: 0.290, od_m: 0.210}   # seg 3, nodes 3-4
      - {length_m: 0.100, od_m: 0.220}   # seg 4, nodes 4-5
      - {length_m: 0.200, od_m: 0.235}   # seg 5, nodes 5-6
      - {length_m: 0.240, od_m: 0.250}   # seg 6, nodes 6-7
      - {length_m: 0.150, od_m: 0.250}   # seg 7, nodes 7-8
      - {length_m: 0.180, od_m: 0.300}   # seg 8, nodes 8-9
      - {length_m: 0.160, od_m: 0.240}   # seg 9, nodes 9-10
      - {length_m: 0.180, od_m: 0.235}   # seg 10, nodes 10-11
      - {length_m: 0.130, od_m: 0.230}   # seg 11, nodes 11-12
      - {length_m: 0.100, od_m: 0.190}   # seg 12, nodes 12-13
      - {length_m: 0.080, od_m: 0.160}   # seg 13, nodes 13-14
      - {length_m: 0.075, od_m: 0.140}   # seg 14, nodes 14-15
      - {length_m: 0.075, od_m: 0.140}   # seg 15, nodes 15-16
      # ASSUMPTION: the membrane coupling (hollow shaft OD 160 / ID 140 mm, 500 mm) takes
      # the place of Table 1's segment 16 (75 mm, D 225 mm) between nodes 16 and 17.
      - {label: coupling, length_m: 0.500, od_m: 0.160, id_m: 0.140}   # seg 16, nodes 16-17
      - {length_m: 0.075, od_m: 0.225}   # seg 17, nodes 17-18
      - {length_m: 0.062, od_m: 0.270}   # seg 18, nodes 18-19
      - {length_m: 0.360, od_m: 0.300}   # seg 19, nodes 19-20
      - {length_m: 0.090, od_m: 0.360}   # seg 20, nodes 20-21
      - {length_m: 0.390, od_m: 0.420}   # seg 21, nodes 21-22
      - {length_m: 0.300, od_m: 0.450}   # seg 22, nodes 22-23
      - {length_m: 0.500, od_m: 0.460}   # seg 23, nodes 23-24
      - {length_m: 0.300, od_m: 0.450}   # seg 24, nodes 24-25
      - {length_m: 0.700, od_m: 0.440}   # seg 25, nodes 25-26
      - {length_m: 0.080, od_m: 0.380}   # seg 26, nodes 26-27
      - {length_m: 0.360, od_m: 0.310}   # seg 27, nodes 27-28
      - {length_m: 0.062, od_m: 0.270}   # seg 28, nodes 28-29
      - {length_m: 0.100, od_m: 0.225}   # seg 29, nodes 29-30
bearings:
  # Paper: support stiffness 1.5e8 N/m (left rotor) and 1e9 N/m (right rotor), isotropic.
  # ASSUMPTION: positions not given; two bearings per rotor near its ends.
  - {name: left_drive_end, node: 2, kxx: 1.5e8, kyy: 1.5e8}
  - {name: left_coupling_end, node: 15, kxx: 1.5e8, kyy: 1.5e8}
  - {name: right_coupling_end, node: 18, kxx: 1.0e9, kyy: 1.0e9}
  - {name: right_outboard, node: 29, kxx: 1.0e9, kyy: 1.0e9}

damping:
  alpha0: 0.0        # paper
  beta0: 0.001       # paper
  # ASSUMPTION: beta0 multiplies the shaft stiffness only. With the bearing stiffness
  # included the damping is so high that the linear orbit at node 24 (81 um at 450 rad/s)
  # barely reaches the 80 um clearance and the paper's rub and jump do not appear; with
  # the shaft only it is about 116 um, so the rub is active at 450 rad/s as in Fig. 2(a).
  include_bearings: false

unbalances:
  # Paper: m*r = 5e-3 kg m at nodes 8 and 9, 4e-2 kg m at nodes 24 and 25.
  # ASSUMPTION: phases not given; all in phase.
  - {node: 8, mr_kg_m: 5.0e-3, phase_deg: 0}
  - {node: 9, mr_kg_m: 5.0e-3, phase_deg: 0}
  - {node: 24, mr_kg_m: 4.0e-2, phase_deg: 0}
  - {node: 25, mr_kg_m: 4.0e-2, phase_deg: 0}

probes:
  - {name: n24_x, node: 24, angle_deg: 0}
  - {name: n24_y, node: 24, angle_deg: 90}
  - {name: n8_x, node: 8, angle_deg: 0}
  - {name: n8_y, node: 8, angle_deg: 90}

speed:
  max_rad_s: 1000.0
  default_rad_s: 450.0

faults:
  rub:
    # Paper: full annular rub at node 24, clearance 8e-5 m, friction 0.15, contact
    # stiffness 1e9 N/m (Fig. 2(b) also 5e8 and 2e9).
    kind: rub
    node: 24
    clearance_m: 8.0e-5
    contact_stiffness_n_per_m: 1.0e9
    friction: 0.15
    radius_m: 0.225       # ASSUMPTION: shaft radius at node 24 (D 450-460 mm)
    active: false
  crack:
    # Not in the paper (it names the crack but does not model it). Breathing crack in
    # the element between nodes 21 and 22 (seg 21, D 420 mm, 390 mm long, near the
    # rub/unbalance station of the right span). ASSUMPTION: depth a/D = 0.4, so the
    # open crack lowers that element's bending stiffness by 75 % (crack normal) and
    # 33 % (along the crack front) - large enough for clear 2x/3x components.
    # Weight-dominated breathing: open while the crack faces -y (open_direction_deg 270).
    kind: crack
    nodes: [21, 22]
    depth_ratio: 0.4
    model: switching
    angle_offset_deg: 0.0
    active: false
  oil_whirl:
    # Not in the paper. Short-bearing (Ocvirk, Guembel pi-film) oil film replacing the
    # 1e9 N/m bearing at node 29 (right rotor, outboard). ASSUMPTIONS: journal D 225 mm
    # (R 112.5 mm, the shaft at node 29), L/D = 0.4 (L 90 mm), radial clearance 170 um
    # (C/R 1.5e-3), oil viscosity 0.04 Pa s (ISO VG 46 near 40 C), static load 16 kN
    # (the bearing's gravity reaction, 16.3 kN). Then the eccentricity ratio is 0.22 at
    # 740 rad/s; the linearised model (film coefficients about the static position +
    # the rest of the rotor) loses stability near 707 rad/s with a whirl at 0.47x running
    # speed: the right rotor's first mode (429 rad/s on its linear bearings) softened by
    # the film. Above it the whirl grows to a limit cycle at 0.46-0.48x (eps ~ 0.84).
    # (Placed on the right rotor: on the left rotor, node 2, the whirling mode stiffens
    # with the orbit up to 607 rad/s > speed/2, so its limit cycle sits at 0.49-0.50x.)
    kind: oil_film
    bearing: right_outboard
    radius_m: 0.1125
    length_m: 0.09
    clearance_m: 1.7e-4
    viscosity_pa_s: 0.04
    load_n: 16000.0
    active: false

diagnosis:
  # Where the comparator looks (docs/diagnosis.md). The rub fault above makes node 24 a rub
  # candidate (80 um); a labyrinth seal at node 8 (left span, the second probe plane) is one
  # too. ASSUMPTION: clearance 60 um (the healthy orbit there reaches it only between ~480
  # and ~650 rad/s, near the second critical), contact stiffness 5e8 N/m.
  clearances:
    - {name: seal_8, node: 8, clearance_m: 6.0e-5, contact_stiffness_n_per_m: 5.0e8, friction: 0.15}
  crack_candidates: all   # every solid shaft element, ranked by the comparator
