# Parameters of the twin's node set (ROS 2 params file: node name -> ros__parameters).
# Start everything with:  rotor-twin launch config/twin.yaml [--duration S] [--scenario FILE]
# or one node:            rotor-twin-integrator --ros-args --params-file config/twin.yaml
# Rotor files are looked up as given, then in the repository's / installed config/ folder.
# Keys /**/<node> match the node in any namespace (rotor-twin launch --namespace NAME puts
# the set under /NAME; the default is /rotor). Topic names are relative to the namespace.
/**/integrator:
  ros__parameters:
    use_sim_time: false          # the integrator owns simulated time and publishes clock
    rotor_file: two_span.yaml
    n_modes: 20                  # Craig-Bampton fixed-interface modes kept
    sample_rate_hz: 10000.0      # probe sample rate [Hz]
    block_size: 100              # samples per ProbeBlock (10 kHz / 100 = 100 blocks/s)
    mode: realtime               # realtime | fast
    max_real_time_factor: 0.0    # fast mode: cap on sim/wall time ratio (0 = as fast as it can)
    blocks_per_call: 10          # fast mode: blocks per stepper call (never past a hold)
    # initial_speed_rad_s: 300.0  # [rad/s]; unset: the rotor file's speed.default_rad_s
    default_ramp_rad_s2: 50.0    # ramp used when a SetSpeed request gives 0 [rad/s^2]
    # faults_active: [rub]       # rotor-file faults active from the start; unset: none

/**/steady_state:
  ros__parameters:
    use_sim_time: true
    rotor_file: two_span.yaml
    n_harmonics: 3
    # n_modes: 20                # HB on the Craig-Bampton model; unset: exact condensation

/**/comparator:
  ros__parameters:
    use_sim_time: true
    rotor_file: two_span.yaml

/**/recorder:
  ros__parameters:
    # simulated time: log_time = the simulated receive time (its topic discovery runs on a
    # steady timer, so it subscribes before the integrator starts /clock)
    use_sim_time: true
    # relative names: this twin's topics; /diagnostics: the statuses of this machine
    topics: [probes, prediction, speed_command, fault_reports, /diagnostics]
    compression: zstd

/**/foxglove_bridge:
  ros__parameters:
    # rotor-twin launch --foxglove: the twin's topics live for Foxglove (open the app,
    # connect to ws://127.0.0.1:8765, import config/foxglove_layout.json)
    use_sim_time: true
    rotor_file: two_span.yaml
    host: 127.0.0.1              # loopback; 0.0.0.0 opens the server to the network
    port: 8765                   # 0: any free port (logged, and on /diagnostics)
