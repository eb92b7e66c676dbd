"""The ROS 2 output adapter: ``groups/<robot>`` in, CDR ROS 2 messages out under ``ros/<robot>/``.

``conversions.py`` turns one decoded ``growl.groups`` payload into ROS messages (``ros_samples``),
``markers.py`` draws it as a ``visualization_msgs/MarkerArray``, ``step.py`` is the pure bytes-in,
(key, encoding, CDR)-out step, ``service.py`` the thin Zenoh runner (``python -m services.ros_bridge``).
docs/PROTOCOL.md, "ROS 2 messages (CDR)", lists the keys and types.
"""
