"""The `selfplay` command: one sub-command per module in `COMMANDS` (selfplay/registry.py)."""

from __future__ import annotations

import argparse
import importlib
import os
import select
import sqlite3
import sys
from collections.abc import Sequence
from typing import NoReturn

from selfplay import __version__
from selfplay.registry import COMMANDS  # one line per sub-command module (selfplay/registry.py)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (`selfplay arena run: error: argument --game: ...`), exit 2.

    argparse prints the whole usage before each error; the line names the flag and what it accepts, and
    `-h` gives the usage. Sub-command parsers are made of this class too.
    """

    def error(self, message: str) -> NoReturn:
        """Print `PROG: error: MESSAGE` (its first line) and exit with status 2."""
        line = message.splitlines()[0] if message else "bad arguments"
        if "arguments are required" in line:
            line += f" (see {self.prog} -h)"
        self.exit(2, f"{self.prog}: error: {line}\n")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command, or (given `argv` that names one) with that one only.

    A command module is named after its command (`selfplay.commands.arena`: `arena`), so `selfplay arena ...`
    registers the arena alone and does not import every learner (torch: ~2 s of start-up); `--help`, no
    command, an unknown one, or a module that adds some other command, register them all.
    """
    parser = Parser(
        prog="selfplay",
        description="Board-game self-play research platform: engines, search, learners and an arena.",
    )

    parser.add_argument("--version", action="version", version=f"selfplay {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    named = _named_module(argv)
    if named is not None:
        importlib.import_module(named).register(sub)
        if argv is not None and _command_word(argv) in sub.choices:
            return parser
        return build_parser()  # the module added another command: every one, as without argv
    for module_name in COMMANDS:
        importlib.import_module(module_name).register(sub)
    return parser


def _command_word(argv: Sequence[str]) -> str | None:
    """The first word of `argv` that is not an option (the command), or None before any (`--help`, `--version`)."""
    for word in argv:
        if word.startswith("-"):
            return None  # an option before the command: top-level help or version, every command listed
        return word
    return None


def _named_module(argv: Sequence[str] | None) -> str | None:
    """The command module named like `argv`'s command (the last part of its module name), if exactly one is."""
    word = None if argv is None else _command_word(argv)
    if word is None:
        return None
    matches = [m for m in COMMANDS if m.rsplit(".", 1)[-1] == word]
    return matches[0] if len(matches) == 1 else None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn expected failures into one-line errors.

    Standard output is line-buffered, so what a command has printed (its header above all) reaches a
    redirected file at once and survives an interrupt or a kill. When the reader of a pipe goes away
    (`selfplay ratings | head`), the command stops quietly with status 141 (128 + SIGPIPE), as a C tool
    killed by SIGPIPE does: no message, and `set -o pipefail` still sees that the output was cut short.
    """
    reconfigure = getattr(sys.stdout, "reconfigure", None)
    if reconfigure is not None:
        reconfigure(line_buffering=True)
    try:
        return _main(argv)
    except BrokenPipeError:
        if stdout_closed():
            return closed_pipe()
        raise


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    for module_name in COMMANDS:  # a command may give its default mode (`arena ...` = `arena run ...`)
        rewrite = getattr(importlib.import_module(module_name), "default_mode", None)
        if rewrite is not None:
            argv = rewrite(argv)
    args = build_parser(argv).parse_args(argv)
    try:
        status = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not as a traceback at exit
    except KeyboardInterrupt:
        print("selfplay: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, sqlite3.Error, RuntimeError) as e:
        if isinstance(e, BrokenPipeError) and stdout_closed():
            return closed_pipe()  # the reader of our output left (`| head`): stop quietly
        # Bad input (specs, moves, files, checkpoints): one line, no traceback.
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"selfplay {args.command}: error: {message}", file=sys.stderr)
        return 2
    return int(status or 0)


def stdout_closed() -> bool:
    """Whether standard output is a pipe (or socket) whose reader has gone: poll reports an error or hang-up on it.

    Tells a closed `| head` from a broken pipe to a child process (gnubg), which stays an error.
    """
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll (Windows), or stdout is no file (captured)
        return False


def closed_pipe() -> int:
    """Point standard output at the null device (so the exit's flush of what is left fails no more) and give 141."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
    return 141


if __name__ == "__main__":
    sys.exit(main())
