# Every group of one frame (a complete snapshot: a group absent here has dissolved or is unseen).
std_msgs/Header header            # stamp = capture time of the camera frame; frame_id = coordinates' frame
uint64 seq                        # the camera frame's sequence number
growl_msgs/TrackedGroup[] groups
