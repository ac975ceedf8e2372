"""`--game NAME[,key=value,...]` for every command: one argparse type over `games.spec`.

The value is checked when the command line is read (an unknown game, option or value is one
argparse error line naming the game's options) and kept as the canonical spec string
(`games.spec.game_spec`), so what a command records is the resolved game whatever the spelling.
"""

from __future__ import annotations

import argparse

import games
from games.spec import GameSpecError, canonical

GAME_METAVAR = "NAME[,key=value]"


def game_type(text: str) -> str:
    """The canonical game spec of `text`; argparse.ArgumentTypeError (one line) if it is not one."""
    try:
        return canonical(text)
    except GameSpecError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def name_only_game_type(learner: str):  # noqa: ANN201 - an argparse type
    """A --game type for learners whose config names the game alone: options beyond the defaults are refused."""

    def parse(text: str) -> str:
        spec = game_type(text)
        if "," in spec:
            raise argparse.ArgumentTypeError(
                f"train {learner} takes a game name only (its config records no game options), got {text!r}; "
                f"games: {', '.join(games.names())}"
            )
        return spec

    return parse


def game_help(what: str = "the game") -> str:
    """Help text for a --game flag: what it names, the games, the option syntax."""
    return f"{what}: {', '.join(games.names())}, with options as NAME,key=value (e.g. backgammon,cube=money)"


def add_game_argument(
    p: argparse.ArgumentParser, *, default: str | None = None, required: bool = False, what: str = "the game", **kw
) -> None:
    """Add `--game NAME[,key=value,...]` to `p` (its value: the canonical spec string, or `default`)."""
    default_text = f" (default {default})" if default is not None else ""
    kind = kw.pop("type", game_type)
    p.add_argument("--game", type=kind, default=default, required=required, metavar=GAME_METAVAR,
                   help=game_help(what) + default_text, **kw)  # fmt: skip


__all__ = ["GAME_METAVAR", "add_game_argument", "game_help", "game_type", "name_only_game_type"]
