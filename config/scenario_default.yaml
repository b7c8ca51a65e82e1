# Default scenario of `rotor-twin launch --scenario default` (the twin's main demo).
# Times are simulated seconds (the integrator's clock). Steps run in order; each waits for
# its time `at_s`. Actions: set_speed {target_rad_s, ramp_rad_s2}, fault {name, action
# inject|change|clear, kind, parameters}, stop.
name: default
mode: fast                  # integrator mode for the scenario (fast: publishes /clock)
max_real_time_factor: 0.0   # cap on simulated/wall time in fast mode (0 = none)
initial_speed_rad_s: 300.0
steps:
  - {at_s: 0.5, set_speed: {target_rad_s: 400.0, ramp_rad_s2: 100.0}}
  - {at_s: 3.0, set_speed: {target_rad_s: 450.0, ramp_rad_s2: 50.0}}
  - {at_s: 5.0, fault: {name: rub, action: inject}}
  - {at_s: 8.0, fault: {name: rub, action: clear}}
  - {at_s: 10.0, fault: {name: crack, kind: crack, action: inject,
                          parameters: {element: 23, depth_ratio: 0.5}}}
  - {at_s: 13.0, stop: true}
