# A speed command the twin acts on (topic speed_command, latched: the last one stays).
# header.stamp: simulated time from which the command acts; header.frame_id: empty (a
# command names no frame).
std_msgs/Header header

# The machine commanded (the twin's namespace without its leading slash, or the rotor
# file's name when the twin runs in the root namespace).
string machine

# Speed the reference rotor runs toward [rad/s].
float64 target_rad_s

# Ramp rate the integrator uses to get there [rad/s^2] (the default ramp when the
# request said 0).
float64 ramp_rad_s2

# Who asked for it: the caller's SetSpeed.source (e.g. "/rotor/twin_launcher: scenario
# default"), or "<integrator node>: initial speed" for the speed it starts at.
string source
