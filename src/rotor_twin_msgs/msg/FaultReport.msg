# A fault detected by comparing measurement and prediction.
std_msgs/Header header

# Fault kind: rub, crack, oil_whirl, ...
string kind

# Confidence of the detection, 0..1 [-].
float64 confidence

# Evidence as key/value pairs (values carry their unit in the key, e.g. "ratio_2x_1x").
diagnostic_msgs/KeyValue[] evidence

# Time the fault was first detected (simulated time).
builtin_interfaces/Time onset

# True while the fault is still detected.
bool active
