"""`--game NAME[,key=value,...]` for every command: one argparse type over `games.spec`.

The value is checked when the command line is read (an unknown game, option or value is one
argparse error line naming the game's options) and kept as a `games.spec.GameSpec`, the canonical
spec, so what a command records (`str(spec)`) is the resolved game whatever the spelling; commands
pass the spec (or the game it makes) on and never parse the text again.
"""

from __future__ import annotations

import argparse

import games
from games.spec import GameSpec, GameSpecError

GAME_METAVAR = "NAME[,key=value]"


def game_type(text: str) -> GameSpec:
    """The canonical game spec of `text`; argparse.ArgumentTypeError (one line) if it is not one."""
    try:
        return GameSpec.parse(text)
    except GameSpecError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def name_only_game_type(learner: str):  # noqa: ANN201 - an argparse type
    """A --game type for learners whose config names the game alone: the name (the config records it, as text);
    options beyond the defaults are refused."""

    def parse(text: str) -> str:
        spec = game_type(text)
        if spec.items:
            raise argparse.ArgumentTypeError(
                f"train {learner} takes a game name only (its config records no game options), got {text!r}; "
                f"games: {', '.join(games.names())}"
            )
        return spec.name

    return parse


def spec_text_game_type(text: str) -> str:
    """A --game type for learners whose config records the game as text: the canonical spec ('backgammon,features=hand')."""
    return str(game_type(text))


def game_help(what: str = "the game") -> str:
    """Help text for a --game flag: what it names, the games, the option syntax."""
    return f"{what}: {', '.join(games.names())}, with options as NAME,key=value (e.g. backgammon,cube=money)"


def add_game_argument(
    p: argparse.ArgumentParser, *, default: str | None = None, required: bool = False, what: str = "the game", **kw
) -> None:
    """Add `--game NAME[,key=value,...]` to `p` (its value: the GameSpec, `default` parsed alike, or None)."""
    default_text = f" (default {default})" if default is not None else ""
    kind = kw.pop("type", game_type)
    p.add_argument("--game", type=kind, default=default, required=required, metavar=GAME_METAVAR,
                   help=game_help(what) + default_text, **kw)  # fmt: skip


__all__ = ["GAME_METAVAR", "add_game_argument", "game_help", "game_type", "name_only_game_type", "spec_text_game_type"]
