# One contact segment, all samples, flat row-major arrays of N samples.
# A closed window (open false, first_sample 0) holds the whole contact; an open one is
# an update while the contact goes on: the samples from first_sample on (docs/contract.md).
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
bool open                # true: the contact goes on and more of this window will follow
uint32 first_sample      # index in the whole window of this message's first sample (0: from the start)
