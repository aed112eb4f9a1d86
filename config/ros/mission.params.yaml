# ROS 2 parameters for the virtual-mooring mission through the node graph (one file for every node).
# `glider-sim launch --config config/ros/mission.params.yaml --out BAG` (this is what `make demo` runs).
# A relative scenario path is resolved against this file's folder.
/**:
  ros__parameters:
    scenario: ../missions/virtual_mooring.yaml   # vehicle, environment, initial state and the mission
dynamics_node:
  ros__parameters:
    dt: 1.0                        # engine step and lockstep tick [s]
    real_time_factor: 0.0          # 0 = as fast as the graph answers; 100 = 100x the wall clock
    lockstep_controllers: [mission_node]
    wait_for_recorder: true        # start only once the recorder subscribes to every topic
    max_wait_s: 5.0                # wall time to wait for a silent node before going on without it
mission_node:
  ros__parameters:
    autostart: true                # false: wait for the /glider/mission/start service
recorder_node:
  ros__parameters:
    chunk_period_s: 1.0            # at most this much sim time is unflushed (SIGKILL loses no more)
    idle_priority: true            # SCHED_IDLE: record on the CPU time the lockstep chain leaves free
