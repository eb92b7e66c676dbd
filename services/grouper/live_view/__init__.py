"""A live page of one robot's people, groups and camera image, served to a browser.

``python -m services.grouper view`` (``services/grouper/cli/view.py``) runs it. The parts, one per file:

- ``camera_image.py``: a camera frame's colour JPEG and intrinsics, read without decoding the depth image;
- ``view_event.py``: the pure step, a groups payload (and its camera image) -> the JSON the page draws;
- ``view_state.py``: what the server holds (latest event per robot, a few images, counters), bounded;
- ``feed.py``: the Zenoh side, subscribing ``groups/*`` and the cameras and feeding the state;
- ``server.py``: the HTTP side (stdlib ``http.server``), the static page and a Server-Sent Events stream;
- ``static/``: the page itself (HTML, JavaScript, CSS; nothing fetched from elsewhere).
"""
