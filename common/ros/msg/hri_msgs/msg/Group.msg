# One interaction group, laid out as ROS4HRI's hri_msgs/Group (REP-155) so its consumers decode it:
# the stamp and frame of the observation, the group's id (a growl group track id, e.g. "g12",
# stable over time) and the ids of its members (person track ids, e.g. "t17").
std_msgs/Header header
string group_id
string[] members
