"""The ROS side of payload_common: the only part of the package that imports rclpy or a
message package.

- :mod:`.topics`: the registry's QoS as rclpy ``QoSProfile``, publishers and subscriptions
  made from registry entries;
- :mod:`.node_runtime`: the main loop of every node, the ``~/rejected`` counter;
- :mod:`.ros_params`: the parameter schema declared on a node, with descriptors;
- :mod:`.conversions`: numpy / sim time -> message objects.

Nodes (``*_node.py``) and the graph tools import it; cores never do.
"""
