"""``python -m services.orientation [COMMAND]``: with no command, runs the orientation service."""

import sys

from common.cli import dispatch

COMMANDS = {
    "serve": ("services.orientation.cli.serve", "run the orientation service on Zenoh (default)"),
    "train": ("services.orientation.cli.train", "train the depth orientation network"),
    "evaluate": ("services.orientation.cli.evaluate", "score the orientation network on crops"),
    "ensemble": ("services.orientation.cli.ensemble", "join trained orientation models into one ensemble"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.orientation", COMMANDS, default="serve"))
