# What defines one recognised (or corrected) skill, read from its contact window: what a
# controller needs to do it again (docs/skills.md). All vectors are unit vectors in the
# base frame (header.frame_id); a parameter the window does not give is NaN (a vector: all
# zeros) and is named in `unknown` with the reason. Never invented.
std_msgs/Header header                 # stamp = when it was extracted; frame_id = the window's base frame
uint32 window_id                       # the contact window (and label) it was read from
string skill                           # one of the skill ids: the final label's, or the teacher's correction
bool corrected                         # true: the skill is the teacher's correction of the label
uint32 model_version                   # the model version of the label it was made for
builtin_interfaces/Time start          # the contact window's start and end
builtin_interfaces/Time end

# The task frame: origin at the tool centre point at the first contact, z along
# contact_normal, x along motion_direction where there is one (else any x across z).
geometry_msgs/Pose task_frame
geometry_msgs/Vector3 contact_normal   # the direction the environment's force on the robot points (pressing, sliding, contour)
geometry_msgs/Vector3 motion_direction # touch: approach (unknown when the window starts at the contact); slide, contour, push: main sliding direction; insert: insertion axis; hand-over: the person's pull
geometry_msgs/Vector3 rotation_axis    # turn: the axis, right-handed with `angle`

# Set-points and thresholds (NaN: not given by this window)
float64 force                          # [N] the force the robot applies along -contact_normal: press level, normal force while sliding or contouring, push and insertion force; turn: the push along the axis
float64 hold_s                         # [s] how long the press level was held
float64 torque                         # [Nm] turn: the torque about rotation_axis while turning
float64 threshold                      # [N] touch: the contact force at which the approach stopped; hand-over: the pull at which the tool was let go (not let go in the window: the pull held)
float64 distance                       # [m] insertion depth, slide length, push displacement
float64 angle                          # [rad] turn: the angle about rotation_axis
float64 duration_s                     # [s] the contact's length
float64 time_limit_s                   # [s] how long an execution may take, guarded moves and search included, before it gives up

# The path of the tool centre point relative to the first contact, in the task frame,
# thinned to at most a few hundred points (slide, contour, push; empty otherwise)
float64[] path                         # 3M: x y z [m]
float64[] path_t                       # M: seconds since the first contact
int8 grasp_start                       # GripperState grasp_status at the first and the last sample
int8 grasp_end
string[] unknown                       # "name: why" for each parameter above the window does not give
