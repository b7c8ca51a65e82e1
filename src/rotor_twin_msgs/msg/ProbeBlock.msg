# A block of displacement samples from all probes of the twin.
# header.stamp: simulated time of the first sample in the block; header.frame_id: empty
# (the probes sit at several planes, each named in probe_names).
std_msgs/Header header

# The machine measured (the twin's namespace without its leading slash, or the rotor
# file's name when the twin runs in the root namespace).
string machine

# Sampling rate of every probe [Hz].
float64 sample_rate_hz

# Probe names, in the order of the blocks in data.
string[] probe_names

# Number of samples of each probe in this block.
uint32 samples_per_probe

# Displacements [m], probe-major: data[p*samples_per_probe + k] is sample k of probe p.
float64[] data

# Spin speed of the reference rotor [rad/s], one per sample.
float64[] speed_rad_s

# Shaft angle of the reference rotor [rad], one per sample.
float64[] shaft_angle_rad

# Simulated times [s] of the once-per-revolution (keyphasor) marks inside the block.
float64[] keyphasor_times

# Block counter, increases by one per block (gaps mean lost blocks).
uint64 sequence

# Commanded speed of the reference rotor (the speed ramp's target) at the block's last
# sample [rad/s]: the healthy steady-state prediction for this speed is what the block is
# compared with (a comparator waits for it rather than use another one).
float64 target_speed_rad_s
