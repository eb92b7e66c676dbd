"""``python -m services.grouper [COMMAND]``: with no command, runs the grouper service."""

import sys

from common.cli import dispatch

COMMANDS = {
    "serve": ("services.grouper.cli.serve", "run the grouper service on Zenoh (default)"),
    "evaluate": ("services.grouper.cli.evaluate", "score a grouping method under a protocol"),
    "predict": ("services.grouper.cli.predict", "write predicted groups for a scene file"),
    "train": ("services.grouper.cli.train", "train a GROWL model and write it with a manifest"),
    "synthesize": ("services.grouper.cli.synthesize", "write synthetic F-formation scenes as training frames"),
    "plot": ("services.grouper.cli.plot", "draw frames and result summaries as PNG"),
    "query": ("services.grouper.cli.query", "get groups/** from a running system and print them"),
    "watch": ("services.grouper.cli.watch", "print groups as they change and refresh a picture of them"),
    "view": ("services.grouper.cli.view", "serve a live page of one robot's people, groups and camera (browser)"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.grouper", COMMANDS, default="serve"))
