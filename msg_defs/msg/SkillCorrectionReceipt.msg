# The classifier's answer to one SkillCorrection: kept or refused, and why.
std_msgs/Header header                     # stamp = when the classifier decided
uint32 window_id                           # the correction answered: its window id ...
builtin_interfaces/Time correction_stamp   # ... and its header stamp
string skill                               # the skill the correction named
bool stored                                # true: durably stored before this receipt was sent
bool confirmed                             # the same skill as the label: kept as a confirmed example
string reason                              # why it was refused; empty when stored
uint32 model_version                       # the first model version that includes it (0 when refused)
