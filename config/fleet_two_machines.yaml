# A fleet: two machines of a plant, one twin each, in one ROS graph.
#   rotor-twin launch --fleet config/fleet_two_machines.yaml [--output DIR] [--foxglove]
# Each machine runs its own node set (integrator, steady_state, comparator, recorder) in
# its namespace (/pump_1/probes, /pump_2/probes, ...; /diagnostics is shared, hardware_id
# = the machine) and records its own bag: DIR/pump_1/bag, DIR/pump_2/bag (DIR defaults to
# runs/fleet_<time>). If one machine fails (a node dies), it is named and the others are
# stopped cleanly, their bags closed complete; Ctrl-C stops them all the same way.
#
# Keys at the top are every machine's defaults (any machine key but namespace):
#   params       ROS 2 params file of the node set (default twin.yaml)
#   rotor_file   set on every node that reads one (default: the params file's)
#   scenario     a scenario file, or "default" (config/scenario_default.yaml)
#   duration_s   instead of a scenario: run this long in simulated time [s]
#   mode         fast | realtime (default: the scenario's, else the params file's)
#   foxglove_port  with --foxglove, the machine's bridge port (default 8765 + its index)
# Relative file names are looked up beside this file, then in the repository's /
# installed config folder.
params: twin.yaml
machines:
  # the paper's two-span rotor on rolling-element bearings: the default scenario (run up,
  # the seal rub injected at 450 rad/s and cleared, then the breathing crack at 215 rad/s)
  - namespace: pump_1
    rotor_file: two_span.yaml
    scenario: default
  # the same shaft on oil-film journal bearings, left running healthy at its default speed
  - namespace: pump_2
    rotor_file: two_span_fluid_film.yaml
    mode: fast
    duration_s: 10.0
