# ROS 2 parameters for flying a Slocum mission file through the node graph: comet's G2 (pump, battery,
# rudder) with mission_node in its Slocum mode. `glider-sim launch --config config/ros/slocum_nsb3.params.yaml
# --out BAG`, or each node with `ros2 run glider_sim <node> --ros-args --params-file <this file>
# [-p mission_file:=DIR/missions/nsb3.mi]`. Every value sits under /** (each node reads the ones it declares).
/**:
  ros__parameters:
    scenario: ../scenarios/slocum_nsb3.yaml   # the G2, a level 45 m seabed, the start at nsb3's first waypoint
    # mission_node: the .mi file (its mafiles/ beside missions/); comet 2019's nsb3 where this machine keeps the
    # shared data: pass -p mission_file:=DIR/nsb3/missions/nsb3.mi for another place
    mission_file: /work/shared/data/slocum/comet2019/nsb3/missions/nsb3.mi
    start_time: 1565000000.0       # m_present_time at sim time 0 [epoch s]: August 2019, comet's deployment
    autostart: true                # false: wait for the /glider/mission/start service
    mission_duration_s: 1800.0     # sim time mission_node flies the mission; 0: until it ends
    # dynamics_node
    dt: 1.0                        # engine step and lockstep tick [s]
    real_time_factor: 0.0          # 0 = as fast as the graph answers
    lockstep_controllers: [mission_node]
    wait_for_recorder: true        # start only once the recorder subscribes to every topic
    max_wait_s: 5.0                # wall time to wait for a silent node before going on without it
    recorder_window_ticks: 200     # flow control: /clock at most this far ahead of the recorder
    # recorder_node
    chunk_period_s: 1.0            # at most this much sim time is unflushed (SIGKILL loses no more)
    idle_priority: true            # SCHED_IDLE while there is CPU to spare (normal when starved)
