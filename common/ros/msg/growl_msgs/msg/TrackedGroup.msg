# One tracked interaction group (growl.groups v2 "groups" entry).
string group_id                   # group track id, stable while the group exists (e.g. "g12")
builtin_interfaces/Duration age   # time since the track was first seen
geometry_msgs/Point center        # mean of the members' floor positions (z = 0), in header.frame_id
string[] member_ids               # person track ids (>= 2)
float32 confidence                # in [0, 1]; NaN when the method gives none
bool tentative                    # true: seen but not yet confirmed (growl.groups "tentative")
