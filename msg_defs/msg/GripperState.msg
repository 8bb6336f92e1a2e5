# State of the two-finger gripper, sampled with the wrench and pose (same header stamp).
std_msgs/Header header
float32 width            # finger distance, normalised 0 = fully open .. 1 = fully closed (as KROCO column 13)
int8 grasp_status        # NO_OBJECT, MOVING or HOLDING (as KROCO column 14)
int8 NO_OBJECT=-1
int8 MOVING=0
int8 HOLDING=1
