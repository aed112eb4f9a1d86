"""The ROS 2 layer: the nodes (thin adapters of the engine and the controllers), the lock-step clock,
the graph launcher and the conversion between engine states and ROS messages."""
