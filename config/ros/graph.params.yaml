# ROS 2 parameters for the glider_sim node graph on an actuator schedule: one file for every node.
# `glider-sim launch --config config/ros/graph.params.yaml --out BAG`, or each node with
# `ros2 run glider_sim <node> --ros-args --params-file <this file> [-p name:=value]`.
# Every value sits under /** (each node reads the ones it declares), so a `-p name:=value` given
# after --params-file overrides it: node-specific entries would outrank the command line.
# A relative scenario is found from this file's folder, the current folder or the package's config.
/**:
  ros__parameters:
    scenario: ../scenarios/virtual_mooring_24h.yaml   # vehicle, environment, initial state, schedule
    # dynamics_node
    dt: 1.0                        # engine step and lockstep tick [s]
    real_time_factor: 0.0          # 0 = as fast as the graph answers; 100 = 100x the wall clock
    lockstep_controllers: [schedule_node]
    wait_for_recorder: true        # start only once the recorder subscribes to every topic
    max_wait_s: 5.0                # wall time to wait for a silent node before going on without it
    recorder_window_ticks: 200     # flow control: /clock at most this far ahead of the recorder
    # recorder_node
    chunk_period_s: 1.0            # at most this much sim time is unflushed (SIGKILL loses no more)
    idle_priority: true            # SCHED_IDLE while there is CPU to spare (normal when starved)
