# A product payload recorded as is (growl.detections, growl.people, growl.groups: msgpack bytes),
# so a recording keeps everything the pipeline said, not only what has a ROS message type.
std_msgs/Header header            # stamp = the payload's stamp_ns; frame_id = its frame (or "")
string key                        # the Zenoh key it was published on
string encoding                   # its Zenoh encoding, e.g. "application/msgpack;growl.groups.v2"
uint8[] data
