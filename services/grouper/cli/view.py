"""``python -m services.grouper view [--port 8090] [--host 127.0.0.1] [--robot R]``: a live page in the browser.

Serves a page (http://HOST:PORT/) that shows one robot's people, facing arrows and tracked groups from
above, and its camera image with the person boxes, updated with every groups payload (the frame rate),
and says so plainly when nothing arrives. It joins Zenoh as a client of the router, like ``watch``; the
page offers every robot that publishes groups. It binds to loopback unless ``--host`` says otherwise
(the page has no login: expose it on a trusted network only). SIGTERM, SIGINT or ``--duration`` stop it.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from common.runtime.service_args import add_service_arguments

    parser.add_argument("--port", type=int, default=8090, help="HTTP port (default %(default)s; 0 picks a free one)")
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default %(default)s, this machine only; 0.0.0.0 for every interface)",
    )
    parser.add_argument(
        "--stale-s",
        type=float,
        default=2.0,
        help="seconds without a groups payload before the page says nothing arrives (default %(default)s)",
    )
    parser.add_argument(
        "--image",
        choices=("inline", "url"),
        default="inline",
        help="how events carry the camera image: inline base64, or a URL the page fetches; inline draws sooner "
        "(benchmarks/bench_live_view.py) (default %(default)s)",
    )
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    add_service_arguments(parser, default_mode="client")


def run(args: argparse.Namespace) -> int:
    from common.runtime.service_args import keys_from_args
    from common.runtime.zenoh_config import open_session, settings_from_args
    from services.grouper.live_view.feed import ViewFeed
    from services.grouper.live_view.server import ViewServer
    from services.grouper.live_view.view_state import ViewState

    logging.basicConfig(level=args.log_level, format="%(asctime)s view %(levelname)s %(message)s")
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port must be in 0..65535, got {args.port}")
    if args.stale_s <= 0:
        raise ValueError(f"--stale-s must be > 0, got {args.stale_s}")
    keys = keys_from_args(args)
    state = ViewState()
    try:
        server = ViewServer((args.host, args.port), state, keys.robot, args.stale_s, default_image_mode=args.image)
    except OSError as exc:
        print(f"view: cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 1
    try:
        session = open_session(settings_from_args(args))
    except ConnectionError as exc:
        server.server_close()
        print(f"view: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    with session:
        feed = ViewFeed(session, keys.namespace, state)
        server.want_camera = feed.want_camera
        feed.want_camera(keys.robot)
        serving = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
        serving.start()
        print(f"view: {server.url} (robot {keys.robot}, groups/{keys.robot}, camera {keys.camera_frame})", flush=True)
        stop.wait(args.duration)
        state.close()  # ends every event stream
        server.shutdown()
        server.server_close()
        feed.close()
    return 0
