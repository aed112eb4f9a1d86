# ROS 2 parameters for the glider_sim node graph (one file for every node).
# `glider-sim launch --config config/ros/graph.params.yaml --out BAG` resolves a relative scenario
# path against this file's folder.
/**:
  ros__parameters:
    scenario: ../scenarios/virtual_mooring_24h.yaml   # vehicle, environment, initial state, schedule
dynamics_node:
  ros__parameters:
    dt: 1.0                        # engine step and lockstep tick [s]
    real_time_factor: 0.0          # 0 = as fast as the graph answers; 100 = 100x the wall clock
    lockstep_controllers: [schedule_node]
    wait_for_recorder: true        # start only once the recorder subscribes to every topic
    max_wait_s: 5.0                # wall time to wait for a silent node before going on without it
recorder_node:
  ros__parameters:
    chunk_period_s: 1.0            # at most this much sim time is unflushed (SIGKILL loses no more)
    idle_priority: true            # SCHED_IDLE: record on the CPU time the lockstep chain leaves free
