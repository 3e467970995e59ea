# The drones' own flight controllers as the simulator models them (real-time mode), sampled
# every sim.clock_period_steps ticks on /sim/command_status.
# header.stamp: sim time of the tick [s]; header.frame_id: empty.
std_msgs/Header header
# Simulator tick index k [-].
uint64 step
# Age of the command each drone 1..4 applies at this tick (tick time minus the command's
# stamp) [s]; -1 before a drone's first command.
float64[4] command_age
# Flight-controller mode of each drone 1..4: 0 offboard (command applied as it is), 1 hold
# (older than sim.command_hold_s: held as it is), 2 level (older than sim.failsafe_level_s:
# attitude levelled, last thrust kept) [-].
uint8[4] mode
# Ticks spent in hold and in level mode by each drone since the start [-].
uint64[4] hold_ticks
uint64[4] level_ticks
# Switches into hold and into level mode by each drone since the start (events) [-].
uint64[4] hold_events
uint64[4] level_events
# Ticks that started more than one period after their deadline, since the start [-].
uint64 late_ticks
