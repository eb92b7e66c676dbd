"""``python -m services.detector [COMMAND]``: with no command, runs the detector service."""

import sys

from common.cli import dispatch

COMMANDS = {
    "serve": ("services.detector.cli.serve", "run the detector service on Zenoh (default)"),
    "evaluate": ("services.detector.cli.evaluate", "score a detector backend on synthetic scenes"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.detector", COMMANDS, default="serve"))
