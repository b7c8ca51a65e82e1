# The two-span rotor of paper case A (config/two_span.yaml) with its right rotor on two
# fluid-film journal bearings instead of the paper's 1e9 N/m supports: short-bearing
# (Ocvirk) films whose eight coefficients are tabled over speed about the journals' static
# positions, computed when the file is loaded from the rotor's static equilibrium under
# gravity (the films' loads and eccentricities come from the static analysis; see
# `rotor-twin static`). Every analysis takes the coefficients at its speed: modes,
# Campbell and critical speeds, unbalance response, the critical-speed map, harmonic
# balance and its continuation. NOT in the paper: an illustration of speed-dependent
# bearings on the paper's rotor. Units SI; node numbers are the paper's.
name: two_span_fluid_film
description: Two-span rotor, right rotor on short-bearing fluid films (speed-dependent)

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
  # Left rotor: the paper's 1.5e8 N/m supports.
  - {name: left_drive_end, node: 2, kxx: 1.5e8, kyy: 1.5e8}
  - {name: left_coupling_end, node: 15, kxx: 1.5e8, kyy: 1.5e8}
  # Right rotor: plain journal bearings, D 225 mm (R 112.5 mm, the shaft there), L/D 0.4,
  # radial clearance 170 um (C/R 1.5e-3), ISO VG 46 near 40 C (0.04 Pa s). ASSUMPTIONS.
  # No load_n: each film carries its share of the weight from the static equilibrium.
  - name: right_coupling_end
    node: 18
    fluid_film: {radius_m: 0.1125, length_m: 0.09, clearance_m: 1.7e-4, viscosity_pa_s: 0.04,
                 speeds_rad_s: {from: 50.0, to: 1000.0, count: 39}}
  - name: right_outboard
    node: 29
    fluid_film: {radius_m: 0.1125, length_m: 0.09, clearance_m: 1.7e-4, viscosity_pa_s: 0.04,
                 speeds_rad_s: {from: 50.0, to: 1000.0, count: 39}}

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
    # As in case A, with a smaller clearance (ASSUMPTION): the films damp the right
    # rotor's critical speed, so its orbit at node 24 stays below the paper's 80 um.
    kind: rub
    node: 24
    clearance_m: 4.0e-5
    contact_stiffness_n_per_m: 1.0e9
    friction: 0.15
    radius_m: 0.225
    active: false
