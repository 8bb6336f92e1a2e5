# The classifier's answer to one SkillCorrection: refused, stored, and later whether a
# model contains it. One receipt when it is stored or refused, and one more when the
# retraining that should contain it succeeds (IN_MODEL) or fails (RETRAIN_FAILED).
uint8 REFUSED=0                            # not stored: reason says why
uint8 STORED=1                             # durably stored; no model contains it yet
uint8 IN_MODEL=2                           # model_version is the first model that contains it
uint8 RETRAIN_FAILED=3                     # the retraining meant to contain it failed (reason); it stays stored
std_msgs/Header header                     # stamp = when the classifier decided
uint32 window_id                           # the correction answered: its window id ...
builtin_interfaces/Time correction_stamp   # ... and its header stamp
string skill                               # the skill the correction named
bool stored                                # true: durably stored before this receipt was sent
bool confirmed                             # the same skill as the label: kept as a confirmed example
string reason                              # why refused, why no model will contain it, or why the retraining failed
uint32 model_version                       # the model version that contains it; 0: none does (yet)
uint8 status                               # one of the constants above
string teacher                             # as the correction named them
bool withdraw                              # the correction was a withdrawal
