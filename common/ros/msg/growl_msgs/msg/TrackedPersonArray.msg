# Every person of one frame.
std_msgs/Header header
uint64 seq
growl_msgs/TrackedPerson[] people
