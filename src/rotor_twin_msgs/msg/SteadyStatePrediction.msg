# Steady-state (harmonic balance) prediction of the probe responses.
std_msgs/Header header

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

# Floquet/Hill stability of the solution.
bool stable

# The nonlinear solver converged.
bool converged

# Wall-clock time of the solve [s].
float64 solve_time_s

# Human-readable status or error message.
string message
