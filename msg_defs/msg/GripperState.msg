# State of the two-finger gripper. Our simulated driver samples it with the wrench and pose
# (same header stamp); a real gripper publishes at its own rate, and the segmenter holds
# its latest state (docs/contract.md, "Sensor topics").
std_msgs/Header header
float32 width            # finger distance, normalised 0 = fully open .. 1 = fully closed (as KROCO column 13); NaN when UNKNOWN
int8 grasp_status        # NO_OBJECT, MOVING, HOLDING or UNKNOWN (as KROCO column 14)
int8 NO_OBJECT=-1
int8 MOVING=0
int8 HOLDING=1
int8 UNKNOWN=-2          # no gripper source, or one that cannot tell (not a KROCO value: KROCO has no such case)
