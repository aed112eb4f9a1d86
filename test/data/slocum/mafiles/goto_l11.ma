behavior_name=goto_list
<start:b_arg>
    b_arg: start_when(enum) 0
    b_arg: list_stop_when(enum) 7
    b_arg: list_when_wpt_dist(m) 100
    b_arg: initial_wpt(enum) 0
    b_arg: num_waypoints(nodim) 2
    b_arg: num_legs_to_run(nodim) -1
<end:b_arg>
<start:waypoints>
# lon lat, DDMM.mmm
725.000  5420.000
725.000  5471.000
<end:waypoints>
