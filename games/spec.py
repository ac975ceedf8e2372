"""Game specs: `NAME[,key=value,...]`, the one syntax for a game and its options everywhere.

`parse_game_spec("backgammon,cube=money,jacoby=false")` -> `("backgammon", {"cube": "money",
"jacoby": False})`: each value is converted to the type the game's constructor declares for the
option (bool, int, float, str; `none` for an optional one); an option declared `object` (or not
annotated, without a default) reaches the game as the text typed, for the game to convert and check. `make_game(text)` builds the game;
`game_spec(game)` writes the canonical spec back — the name, then every option whose resolved
value differs from the default game's, in the game's own order — so two spelling of one game
(`backgammon` and `backgammon,scoring=gammons`) have one identity, and `make_game(game_spec(g))`
rebuilds `g`. A bad spec is one `GameSpecError` line naming what was wrong and the game's options.
"""

from __future__ import annotations

import functools
import inspect
import types
import typing
from typing import Any

import games
from games.base import Game

TRUE = ("true", "yes", "on", "1")
FALSE = ("false", "no", "off", "0")


class GameSpecError(ValueError):
    """A game spec that names no game, an option the game lacks, or a value the option does not take."""


def option_types(name: str) -> dict[str, tuple[type | None, bool, Any]]:
    """{option: (type or None, optional, default)} as the game's constructor declares them (keyword parameters).

    The type is None for an option the game converts itself (annotated `object`/`Any`).
    """
    factory = games.game_factory(name)
    try:
        hints = typing.get_type_hints(factory.__init__ if isinstance(factory, type) else factory)
    except Exception:  # an annotation that does not resolve: fall back to the defaults' types
        hints = {}
    out: dict[str, tuple[type | None, bool, Any]] = {}
    for p in inspect.signature(factory).parameters.values():
        if p.kind not in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            continue
        default = None if p.default is p.empty else p.default
        hint = hints.get(p.name, type(default) if default is not None else object)
        if hint in (object, Any):
            out[p.name] = (None, False, default)
            continue
        args = typing.get_args(hint)
        optional = (typing.get_origin(hint) in (typing.Union, types.UnionType)) and type(None) in args
        base = next((a for a in args if a is not type(None)), str) if optional else hint
        if typing.get_origin(base) is typing.Literal:
            base = type(typing.get_args(base)[0])
        if base not in (bool, int, float, str):
            base = str
        out[p.name] = (base, optional, default)
    return out


def options_text(name: str) -> str:
    """'scoring=<str> (default gammons), ...': the options a game accepts, for error lines and help."""
    parts = []
    for key, (kind, optional, default) in option_types(name).items():
        kind_text = "value" if kind is None else kind.__name__ + ("|none" if optional else "")
        parts.append(f"{key}=<{kind_text}> (default {format_value(default)})")
    return ", ".join(parts) or "none"


def format_value(value: Any) -> str:
    """An option value as a spec writes it: true/false, none, numbers and words as they are."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _convert(name: str, key: str, text: str, kind: type | None, optional: bool) -> Any:
    if kind is None:
        return text  # the game converts (and checks) this option itself
    if optional and text.lower() == "none":
        return None
    if kind is bool:
        if text.lower() in TRUE:
            return True
        if text.lower() in FALSE:
            return False
        raise GameSpecError(f"game {name!r}: option {key}={text!r} is not a bool (true/false); options: "
                            f"{options_text(name)}")  # fmt: skip
    try:
        return kind(text)
    except ValueError:
        raise GameSpecError(
            f"game {name!r}: option {key}={text!r} is not a{'n' if kind is int else ''} {kind.__name__}; "
            f"options: {options_text(name)}"
        ) from None


def parse_game_spec(text: str) -> tuple[str, dict[str, Any]]:
    """(name, options converted to the game's types) from 'NAME[,key=value,...]'; GameSpecError if bad."""
    if not isinstance(text, str) or not text.strip():
        raise GameSpecError(f"empty game spec; known games: {', '.join(games.names())}")
    name, *items = (part.strip() for part in text.strip().split(","))
    if name not in games.names():
        raise GameSpecError(f"unknown game {name!r}; known games: {', '.join(games.names())} "
                            "(options follow the name: NAME,key=value,...)")  # fmt: skip
    declared = option_types(name)
    options: dict[str, Any] = {}
    for item in items:
        key, eq, value = (s.strip() for s in item.partition("="))
        if not item or not eq or not key or not value:
            raise GameSpecError(f"game spec {text!r}: {item!r} is not key=value; options of {name}: "
                                f"{options_text(name)}")  # fmt: skip
        if key not in declared:
            raise GameSpecError(f"game {name!r} has no option {key!r}; options: {options_text(name)}")
        if key in options:
            raise GameSpecError(f"game spec {text!r} gives option {key!r} twice")
        options[key] = _convert(name, key, value, *declared[key][:2])
    return name, options


def make_game(text: str, **extra: Any) -> Game:
    """The game of spec `text` (e.g. 'backgammon,match=7'), `extra` options laid over it; one-line errors."""
    name, options = parse_game_spec(text)
    options.update(extra)
    try:
        return games.make(name, **options)
    except ValueError as e:  # the game's own refusal (a value out of range, exclusive options)
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise GameSpecError(f"{message}; options of {name}: {options_text(name)}") from None


def game_spec(game: Game) -> str:
    """The canonical spec of `game`: its name and each resolved option that differs from the default game's."""
    return _spec(game.name, tuple(game.options.items()))


@functools.lru_cache(maxsize=256)  # the arena asks once per game played: build the default game once
def _spec(name: str, options: tuple[tuple[str, Any], ...]) -> str:
    defaults = games.make(name).options
    changed = [f"{k}={format_value(v)}" for k, v in options if k not in defaults or defaults[k] != v]
    return ",".join([name, *changed])


def canonical(text: str) -> str:
    """The canonical spec of the game `text` names ('backgammon,scoring=gammons' -> 'backgammon')."""
    return game_spec(make_game(text))


def has_option(name: str, key: str) -> bool:
    """Whether the game `name` declares option `key` (e.g. whether it has matches: `match`)."""
    return key in option_types(name)


__all__ = [
    "GameSpecError",
    "canonical",
    "format_value",
    "game_spec",
    "has_option",
    "make_game",
    "option_types",
    "options_text",
    "parse_game_spec",
]
