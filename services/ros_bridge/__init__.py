"""The ROS 2 output adapter: ``groups/<robot>`` in, CDR ROS 2 messages out under ``ros/<robot>/``.

The conversion itself is shared with the recordings, so it lives in ``common/ros/``:
``group_messages.py`` turns one decoded ``growl.groups`` payload into ROS messages (``ros_samples``),
``group_markers.py`` draws it as a ``visualization_msgs/MarkerArray``. Here: ``step.py``, the pure
bytes-in, (key, encoding, CDR)-out step, ``publishers.py`` and ``service.py``, the thin Zenoh runner
(``python -m services.ros_bridge``).
docs/PROTOCOL.md, "ROS 2 messages (CDR)", lists the keys and types.
"""
