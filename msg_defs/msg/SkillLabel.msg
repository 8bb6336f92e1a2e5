# The classifier's verdict on one contact window.
std_msgs/Header header   # stamp = when the label was computed
uint32 window_id
builtin_interfaces/Time start
builtin_interfaces/Time end
string skill             # one of the skill ids (touch, press, press_and_slide, contour, insert, hand_over, turn, push)
float32 confidence       # 0..1
string[] skills          # all classes the model knows, in its order
float32[] probabilities  # same length as skills, sums to 1
uint32 model_version     # increases with every retraining
bool unfamiliar          # the window is unlike the model's training windows: ask the teacher, do not trust the skill
float32 novelty          # how unlike: 0 typical of training, unfamiliar above 1 (definition in docs/recognition.md)
bool provisional         # true: a label of the window so far, while its contact goes on; the final label has false
float32 progress         # how far into a typical window of the skill the contact is: 1 for a final label
