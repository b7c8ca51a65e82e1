# How far a consumer of probes has got (topic progress, in the twin's namespace). In fast mode the
# integrator publishes the next block only when every consumer it paces with has taken the
# previous one, so every node works within one block of the simulated clock.
std_msgs/Header header

# Fully qualified name of the consumer node (e.g. /rotor/comparator).
string node

# ProbeBlock.sequence of the last block fully processed; -1 before the first one.
int64 sequence
