"""ROS 2 adapters (rclpy). Only this subpackage imports ROS; the engine in glider_sim does not."""
