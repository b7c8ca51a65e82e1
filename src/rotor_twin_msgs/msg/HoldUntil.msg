# How far the integrator may step (topic hold_until, latched): a scenario runner holds the
# twin until it is ready, then at each step's time, so commands act at exactly that time.
# header.stamp: when it was sent (the sender's clock); header.frame_id: empty.
std_msgs/Header header

# Simulated time the integrator may step up to [s]; +inf: run freely.
float64 sim_time_s
