# A node's count of rejected input messages (non-finite or out-of-range fields).
std_msgs/Header header
# Fully qualified name of the node that rejected them.
string node
uint64 rejected_messages
# Topic and reason of the latest rejection.
string last_topic
string last_reason
