# The teacher's verdict on a label; the same skill as the label means "accepted".
std_msgs/Header header
uint32 window_id
string skill
string teacher           # who judged (at most 64 characters; empty: the teacher nobody named)
bool withdraw            # true: take back the latest verdict on window_id (skill is then ignored)
