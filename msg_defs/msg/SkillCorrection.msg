# The teacher's verdict on a label; the same skill as the label means "accepted".
std_msgs/Header header
uint32 window_id
string skill
