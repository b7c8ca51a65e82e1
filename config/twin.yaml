# Parameters of the twin's node set (ROS 2 params file: node name -> ros__parameters).
# Start everything with:  rotor-twin launch config/twin.yaml [--duration S] [--scenario FILE]
# or one node:            rotor-twin-integrator --ros-args --params-file config/twin.yaml
# Rotor files are looked up as given, then in the repository's / installed config/ folder.
integrator:
  ros__parameters:
    use_sim_time: false          # the integrator owns simulated time and publishes /clock
    rotor_file: two_span.yaml
    n_modes: 20                  # Craig-Bampton fixed-interface modes kept
    sample_rate_hz: 10000.0      # probe sample rate [Hz]
    block_size: 100              # samples per ProbeBlock (10 kHz / 100 = 100 blocks/s)
    mode: realtime               # realtime | fast
    max_real_time_factor: 0.0    # fast mode: cap on sim/wall time ratio (0 = as fast as it can)
    blocks_per_call: 10          # fast mode: blocks per stepper call (never past a hold)
    initial_speed_rad_s: -1.0    # < 0: the rotor file's speed.default_rad_s
    default_ramp_rad_s2: 50.0    # ramp used when a SetSpeed request gives 0 [rad/s^2]
    faults_active: [""]          # rotor-file faults active from the start ("" = none)

steady_state:
  ros__parameters:
    use_sim_time: true
    rotor_file: two_span.yaml
    n_harmonics: 3
    n_modes: -1                  # HB on the Craig-Bampton model with n modes; -1: exact

comparator:
  ros__parameters:
    use_sim_time: true
    rotor_file: two_span.yaml

recorder:
  ros__parameters:
    # simulated time: log_time = the simulated receive time (its topic discovery runs on a
    # steady timer, so it subscribes before the integrator starts /clock)
    use_sim_time: true
    topics: [/rotor/probes, /rotor/prediction, /rotor/speed_command, /rotor/fault_reports,
             /diagnostics]
    compression: zstd
