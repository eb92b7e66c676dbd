# One person on the floor plane (growl.people entry).
string track_id                   # person id (a track id such as "t17", or an external tracker's id)
geometry_msgs/Pose pose           # position (z = 0) and facing as a yaw quaternion, in header.frame_id
geometry_msgs/Vector3 velocity    # m/s on the floor plane; zero when unknown
builtin_interfaces/Duration age   # time since the track began; zero when unknown
