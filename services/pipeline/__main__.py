"""``python -m services.pipeline COMMAND``: commands over the whole offline chain (detector ->
orientation -> grouper), which belongs to no single service."""

import sys

from common.cli import dispatch

COMMANDS = {
    "evaluate": ("services.pipeline.cli.evaluate", "synthetic scenes -> detector -> orientation -> groups, scored"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.pipeline", COMMANDS, default=None))
