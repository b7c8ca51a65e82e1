# Steady-state (harmonic balance) prediction of the probe responses.
# header.stamp: simulated time of publication; header.frame_id: empty (the probes sit at
# several planes, each named in probes[].probe_name).
std_msgs/Header header

# Stability of the solution.
uint8 STABILITY_UNKNOWN=0
uint8 STABILITY_STABLE=1
uint8 STABILITY_UNSTABLE=2

# The machine predicted (as ProbeBlock.machine).
string machine

# Spin speeds of the rotors [rad/s] the prediction was computed for.
float64[] speeds_rad_s

# Frequencies of the retained harmonics [rad/s].
float64[] harmonic_frequencies_rad_s

# Harmonic indices, flattened n_harmonics x n_base (row-major):
# harmonic h has frequency sum_b harmonic_indices[h*n_base_frequencies + b] * base_b.
int32[] harmonic_indices

# Number of base frequencies (columns of harmonic_indices).
uint32 n_base_frequencies

# Complex amplitudes per probe.
HarmonicAmplitude[] probes

# Predicted orbit at the first probe [m].
float64[] orbit_x
float64[] orbit_y

# Floquet (harmonic balance) or eigenvalue (linear model) stability: one of the
# STABILITY_ constants; UNKNOWN when it was not computed or the solve failed.
uint8 stability

# The nonlinear solver converged.
bool converged

# Wall-clock time of the solve [s].
float64 solve_time_s

# Human-readable status or error message.
string message
