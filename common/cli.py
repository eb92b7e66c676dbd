"""A small sub-command dispatcher shared by the services' ``__main__`` modules.

Each sub-command lives in its own module with two functions::

    def add_arguments(parser: argparse.ArgumentParser) -> None: ...
    def run(args: argparse.Namespace) -> int: ...

Modules are imported only when their command runs, so ``--help`` and light commands stay fast.
User errors (``UserError``, ``ValueError`` from validation, missing files) print one line and exit
with status 2 — no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn


class UserError(Exception):
    """A mistake in the command line or input files; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's default prints usage too; keep it one line
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def dispatch(prog: str, commands: dict[str, tuple[str, str]], default: str | None, argv: Sequence[str] | None = None) -> int:
    """Run ``prog COMMAND ...``; ``commands`` maps name -> (module, help). ``default`` runs when no
    command is given (the service itself)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if default is not None and (not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help"))):
        argv.insert(0, default)
    parser = _Parser(prog=prog)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    chosen = argv[0] if argv and argv[0] in commands else None
    modules = {}
    for name, (module_name, help_text) in commands.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            modules[name] = importlib.import_module(module_name)
            modules[name].add_arguments(p)
    args = parser.parse_args(argv)
    module = modules.get(args.command)
    if module is None:  # argparse rejects unknown commands first, so only a bug in this function gets here
        raise RuntimeError(f"{prog}: command {args.command!r} parsed but its module {commands[args.command][0]} not imported")
    try:
        return int(module.run(args) or 0)
    except (UserError, ValueError, FileNotFoundError) as exc:
        sys.stderr.write(f"{prog} {args.command}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        return 130
