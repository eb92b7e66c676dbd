"""``python -m services.sources COMMAND``: feed the pipeline."""

import sys

from common.cli import dispatch

COMMANDS = {
    "demo": ("services.sources.cli.demo", "publish synthetic RGB-D frames where people form, change and leave groups"),
    "replay": ("services.sources.cli.replay", "publish a dataset from ../shared as people payloads (third-person mode)"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.sources", COMMANDS, default=None))
