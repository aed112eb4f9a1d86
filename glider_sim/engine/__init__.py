"""The engine: the vehicle model, the 6-DOF kernel, actuators, sensors, environment and the simulator
loop. It imports no ROS and nothing of the layers above it (the contracts in .importlinter)."""
