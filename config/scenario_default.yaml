# Default scenario of `rotor-twin launch --scenario default` and `rotor-twin demo` (the
# twin's main job, `./twin run`), on the two-span rotor (config/two_span.yaml).
# Times are simulated seconds (the integrator's clock); the launcher holds the integrator
# at each step's time, so every step acts exactly then. Steps run in order. Actions:
# set_speed {target_rad_s, ramp_rad_s2}, fault {name, action inject|change|clear, kind,
# parameters}, stop.
#
# Why these times: after a speed change the comparator waits for the speed to be steady,
# then 0.5 s and 32 revolutions (settling of the free transient the change excites), then
# needs two windows of 32 revolutions above threshold to raise a flag (about 1 s at
# 450 rad/s, 2 s at 215 rad/s). Each phase leaves room for that.
name: default
mode: fast                  # integrator mode for the scenario (fast: publishes /clock)
max_real_time_factor: 0.0   # cap on simulated/wall time in fast mode (0 = none)
initial_speed_rad_s: 100.0
steps:
  # run up to 300 rad/s (2 s ramp), healthy
  - {at_s: 0.5, set_speed: {target_rad_s: 300.0, ramp_rad_s2: 100.0}}
  # to 450 rad/s, just above the first critical (429 rad/s): the healthy orbit at node 24
  # is 116 um, beyond the 80 um seal clearance the comparator knows - and still healthy
  - {at_s: 4.5, set_speed: {target_rad_s: 450.0, ramp_rad_s2: 50.0}}
  # the seal rub of the rotor file (node 24, clearance 80 um, 1e9 N/m, friction 0.15):
  # at 450 rad/s the orbit reaches the seal, which holds it near 90 um
  - {at_s: 9.5, fault: {name: rub, action: inject}}
  - {at_s: 12.0, fault: {name: rub, action: clear}}
  # to 215 rad/s: half the first critical speed, where a breathing crack's 2x is resonant
  - {at_s: 13.5, set_speed: {target_rad_s: 215.0, ramp_rad_s2: 50.0}}
  # the breathing crack of the rotor file (element 21-22, depth a/D 0.4, switching)
  - {at_s: 21.0, fault: {name: crack, action: inject}}
  - {at_s: 25.0, stop: true}
