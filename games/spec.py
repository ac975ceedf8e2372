"""Game specs: `NAME[,key=value,...]`, the one syntax for a game and its options everywhere.

`GameSpec` is the value: `GameSpec.parse("backgammon,cube=money,jacoby=false")` checks the text
once (at the edge: the `--game` argument, a stored game) and gives the canonical spec — each value
converted to the type the game's constructor declares for the option (bool, int, float, str; `none`
for an optional one; an option declared `object`, or not annotated without a default, reaches the
game as the text typed, for the game to convert and check), resolved by building the game once.
`GameSpec.of(game)` is a built game's spec; `spec.make()` builds the game; `str(spec)` is the
canonical text — the name, then every option whose resolved value differs from the default game's,
in the game's own order — so two spellings of one game (`backgammon` and
`backgammon,scoring=gammons`) parse to one equal spec, and `GameSpec.parse(str(s)) == s`. Code
passes the spec (or the Game) on; text appears only where it is read, stored or printed.
`make_game(text)` builds a game from text at once (scripts and tests). A bad spec is one
`GameSpecError` line naming what was wrong and the game's options.
"""

from __future__ import annotations

import functools
import inspect
import types
import typing
from dataclasses import dataclass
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
    """'scoring=<str> (default gammons), ...': the options a game accepts, for error lines and help.

    A factory whose parameter default stands for something else (backgammon's `jacoby=None`: on in money
    play) says what in its `option_defaults` ({option: text}), printed in place of the parameter's default.
    """
    said = getattr(games.game_factory(name), "option_defaults", {})
    parts = []
    for key, (kind, optional, default) in option_types(name).items():
        kind_text = "value" if kind is None else kind.__name__ + ("|none" if optional else "")
        parts.append(f"{key}=<{kind_text}> (default {said.get(key, format_value(default))})")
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


@dataclass(frozen=True)
class GameSpec:
    """A game and its options: `parse(text)` and `of(game)` give the canonical spec, `make()` the game, `str()` the text.

    `items` are (option, value) pairs, values in the game's types (resolved: what `game.options` says),
    only those that differ from the default game's. The spec is hashable and pickles small, so the
    arena hands it to worker processes and keys its caches by it.
    """

    name: str
    items: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def parse(cls, text: str) -> GameSpec:
        """The canonical spec of the game `text` names ('backgammon,scoring=gammons' -> backgammon); GameSpecError if bad."""
        if not isinstance(text, str):
            parse_game_spec(text)  # raises: not a spec
        return _parse(text.strip())

    @classmethod
    def of(cls, game: Game) -> GameSpec:
        """The canonical spec of a built game: its name and each resolved option that differs from the default game's."""
        return _of(game.name, tuple(game.options.items()))

    @property
    def options(self) -> dict[str, Any]:
        """{option: value} of the options that differ from the default game's."""
        return dict(self.items)

    def make(self, **extra: Any) -> Game:
        """The game (a new one each call), `extra` options laid over the spec's; GameSpecError if the game refuses."""
        return _build(self.name, {**self.options, **extra})

    def with_options(self, **options: Any) -> GameSpec:
        """The canonical spec of this game with `options` laid over it (e.g. match=7); GameSpecError if the game refuses."""
        return GameSpec.of(self.make(**options))

    def __str__(self) -> str:
        return ",".join([self.name, *(f"{k}={format_value(v)}" for k, v in self.items)])

    def __format__(self, format_spec: str) -> str:
        return format(str(self), format_spec)


def _build(name: str, options: dict[str, Any]) -> Game:
    try:
        return games.make(name, **options)
    except ValueError as e:  # the game's own refusal (a value out of range, exclusive options)
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise GameSpecError(f"{message}; options of {name}: {options_text(name)}") from None


@functools.lru_cache(maxsize=256)  # the arena parses each stored game's spec: build each game once
def _parse(text: str) -> GameSpec:
    return GameSpec.of(_build(*parse_game_spec(text)))


@functools.lru_cache(maxsize=256)  # the arena asks once per game played: build the default game once
def _of(name: str, options: tuple[tuple[str, Any], ...]) -> GameSpec:
    defaults = games.make(name).options
    return GameSpec(name, tuple((k, v) for k, v in options if k not in defaults or defaults[k] != v))


def make_game(text: str, **extra: Any) -> Game:
    """The game of spec `text` (e.g. 'backgammon,match=7'), `extra` options laid over it; one-line errors."""
    name, options = parse_game_spec(text)
    return _build(name, {**options, **extra})


def has_option(name: str, key: str) -> bool:
    """Whether the game `name` declares option `key` (e.g. whether it has matches: `match`)."""
    return key in option_types(name)


__all__ = [
    "GameSpec",
    "GameSpecError",
    "format_value",
    "has_option",
    "make_game",
    "option_types",
    "options_text",
    "parse_game_spec",
]
