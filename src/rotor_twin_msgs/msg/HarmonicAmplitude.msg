# Complex harmonic amplitudes of one probe, x(t) = Re(sum_h X_h e^{i w_h t}).
string probe_name

# Real parts [m, 0-peak], one per harmonic.
float64[] real

# Imaginary parts [m, 0-peak], one per harmonic.
float64[] imag
