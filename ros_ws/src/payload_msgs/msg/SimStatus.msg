# Simulator health, published once per step and whenever a command timeout occurs.
std_msgs/Header header
# Last completed step index.
uint64 step
# Number of step periods in which at least one drone command did not arrive in time.
uint64 command_timeouts
# Drone indexes (1..4) whose command for the current step is missing (empty when none).
uint8[] missing_drones
# Number of received messages rejected (non-finite or out of range).
uint64 rejected_messages
# Wall time from publishing a step's measurements to having its four commands [ms]:
# median and 99th percentile over the run so far (the graph's per-step round trip).
float64 step_latency_median_ms
float64 step_latency_p99_ms
# True when the simulator stopped stepping (duration reached or fatal error).
bool finished
# Human-readable reason for the last warning or the finish ('' when none).
string reason
