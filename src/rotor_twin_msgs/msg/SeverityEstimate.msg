# How large a flagged fault is: the fitted parameters of the rotor file's fault that
# explain the measured order vectors (harmonic balance / influence coefficients, see
# docs/diagnosis.md), with 95 % intervals. SI units; units[i] is the unit of names[i].

uint8 STATUS_NONE=0       # not estimated (the fault kind has no estimator, or none asked)
uint8 STATUS_ESTIMATED=1  # values and intervals filled in
uint8 STATUS_FAILED=2     # no estimate: reason says why
uint8 status

# The rotor file's fault whose parameters were fitted (e.g. "rub", "crack"), or
# "unbalance".
string fault

# Parameter names (e.g. "clearance_m"), their units ("m", "N/m", "1"), the fitted values
# and the lower / upper bounds of their 95 % intervals.
string[] names
string[] units
float64[] values
float64[] lower
float64[] upper

# The steady speeds whose order vectors were fitted [rad/s].
float64[] speeds_rad_s

# Reduced chi-square of the fit (NaN when not estimated) [-].
float64 chi2_reduced

# Why the estimate failed, or a note on it (e.g. why an interval is wide).
string reason
