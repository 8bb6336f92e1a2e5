# Ground truth for one demonstrated skill, published by a scripted teacher (simulation) or a person.
std_msgs/Header header
uint32 demo_id
string skill
builtin_interfaces/Time start
builtin_interfaces/Time end
string tool
string environment
