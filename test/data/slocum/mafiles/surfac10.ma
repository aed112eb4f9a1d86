behavior_name=surface
<start:b_arg>
    b_arg: c_use_bpump(enum)      2
    b_arg: c_bpump_value(X)  1000.0
    b_arg: c_use_pitch(enum)      3  # servo on pitch
    b_arg: c_pitch_value(X)  0.4363
    b_arg: end_action(enum)       0  # quit
    b_arg: gps_wait_time(s)     120
<end:b_arg>
