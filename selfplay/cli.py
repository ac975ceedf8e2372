"""The `selfplay` command: one sub-command per module in `COMMANDS` (selfplay/registry.py)."""

from __future__ import annotations

import argparse
import importlib
import sqlite3
import sys
from collections.abc import Sequence

from selfplay import __version__
from selfplay.registry import COMMANDS  # one line per sub-command module (selfplay/registry.py)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="selfplay",
        description="Board-game self-play research platform: engines, search, learners and an arena.",
    )

    parser.add_argument("--version", action="version", version=f"selfplay {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module_name in COMMANDS:
        importlib.import_module(module_name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn expected failures into one-line errors."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    for module_name in COMMANDS:  # a command may give its default mode (`arena ...` = `arena run ...`)
        rewrite = getattr(importlib.import_module(module_name), "default_mode", None)
        if rewrite is not None:
            argv = rewrite(argv)
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except KeyboardInterrupt:
        print("selfplay: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, sqlite3.Error, RuntimeError) as e:
        # Bad input (specs, moves, files, checkpoints): one line, no traceback.
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"selfplay {args.command}: error: {message}", file=sys.stderr)
        return 2
    return int(status or 0)


if __name__ == "__main__":
    sys.exit(main())
