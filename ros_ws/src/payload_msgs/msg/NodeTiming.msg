# Timing of one node of the graph, cumulative since the node started (published about once
# per second of wall time on ~/timing, and once more when the node stops).
# header.stamp: sim time of the newest sample the node had used [s]; frame_id: empty.
std_msgs/Header header
# Fully qualified name of the node [-].
string node
# Timing mode of the graph: 'lockstep' or 'realtime' [-].
string timing
# Number of triggers the node computed (control steps; simulator ticks) [-].
uint64 samples
# Wall time from the trigger (arrival of the sample that triggered the computation) to the
# publication of the result: median, 99th percentile and maximum [ms].
float64 latency_median_ms
float64 latency_p99_ms
float64 latency_max_ms
# Inputs whose age is measured (e.g. 'radio', 'cmd_1'); the arrays below are parallel [-].
string[] input_names
# Age of each input when it was used, in sim time (sample stamp minus the input's source
# stamp): median, 99th percentile and maximum [ms].
float64[] input_age_median_ms
float64[] input_age_p99_ms
float64[] input_age_max_ms
# Named event counters (e.g. 'radio_lost', 'deadline_missed', 'late_ticks',
# 'fallback_extrapolated'); parallel arrays [-].
string[] counter_names
uint64[] counter_values
