# A fault detected by comparing measurement and prediction.
# header.stamp: simulated time of the analysis window end that raised or cleared it;
# header.frame_id: the measurement plane it was located at (e.g. "node_24"), a frame.
std_msgs/Header header

# Fault kinds the comparator reports.
string KIND_RUB="rub"
string KIND_CRACK="crack"
string KIND_OIL_WHIRL="oil_whirl"
string KIND_OIL_WHIP="oil_whip"
string KIND_SYNC_CHANGE="sync_change"

# The machine diagnosed (as ProbeBlock.machine).
string machine

# Fault kind: one of the KIND_ constants.
string kind

# Confidence of the detection, 0..1 [-].
float64 confidence

# Evidence as key/value pairs (values carry their unit in the key, e.g. "ratio_2x_1x").
diagnostic_msgs/KeyValue[] evidence

# Time the fault was first detected (simulated time).
builtin_interfaces/Time onset

# True while the fault is still detected.
bool active

# How large the fault is (status STATUS_NONE when it was not estimated, e.g. in a
# cleared report or for oil whirl): the fitted parameters with their intervals.
SeverityEstimate severity
