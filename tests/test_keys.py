"""Key layout (common/keys.py): namespacing, defaults, and refusal of unusable ids."""

import pytest

from common.keys import ALL_GROUPS, DEFAULT_NAMESPACE, DEFAULT_ROBOT, Keys, check_chunk, service_from_key


def test_default_layout():
    k = Keys()
    assert (k.namespace, k.robot) == (DEFAULT_NAMESPACE, DEFAULT_ROBOT) == ("growl", "robot")
    assert k.camera_frame == "growl/robot/camera/rgbd"
    assert k.detections == "growl/robot/detections"
    assert k.people == "growl/robot/people"
    assert k.groups == "groups/robot"
    assert k.alive("detector") == "growl/robot/alive/detector" and k.alive_all == "growl/robot/alive/*"
    assert k.info("grouper") == "growl/robot/info/grouper" and k.info_all == "growl/robot/info/*"
    assert k.stats("orientation") == "growl/robot/stats/orientation"
    assert ALL_GROUPS == "groups/**"
    assert service_from_key(k.alive("orientation")) == "orientation"


def test_namespace_and_robot_isolate():
    a, b = Keys("test1", "r1"), Keys("test2", "r1")
    assert a.people != b.people and a.camera_frame.startswith("test1/r1/")
    assert Keys("x", "r2").groups == "groups/r2"


@pytest.mark.parametrize("bad", ["", "a/b", "r*", "r$1", "@hidden", "a b", "what?", "x#y", "**"])
def test_bad_ids_are_refused_with_a_reason(bad):
    with pytest.raises(ValueError, match=r"robot id|must be a non-empty"):
        Keys(robot=bad)
    with pytest.raises(ValueError, match=r"namespace (must be a non-empty|.* may only contain)"):
        check_chunk(bad, "namespace")


def test_keys_are_valid_zenoh_key_expressions():
    import zenoh

    k = Keys("ns-1", "robot_2.a")
    for key in (k.camera_frame, k.detections, k.people, k.groups, k.alive("grouper"), k.info_all, ALL_GROUPS):
        zenoh.KeyExpr(key)
    assert zenoh.KeyExpr(ALL_GROUPS).includes(zenoh.KeyExpr(k.groups))
    assert zenoh.KeyExpr(k.info_all).includes(zenoh.KeyExpr(k.info("detector")))
