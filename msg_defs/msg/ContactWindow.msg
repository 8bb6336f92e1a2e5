# One contact segment, all samples, flat row-major arrays of N samples.
std_msgs/Header header   # stamp = time of the last sample, frame_id = base frame
uint32 id                # never repeats, also across segmenter restarts
builtin_interfaces/Time start
builtin_interfaces/Time end
float64[] t              # N sample times, seconds since start
float64[] position       # 3N: x y z [m]
float64[] orientation    # 4N: x y z w
float64[] force          # 3N [N]
float64[] torque         # 3N [Nm]
float32[] gripper_width  # N
int8[] grasp_status      # N
