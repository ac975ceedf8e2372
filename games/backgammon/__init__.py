"""Backgammon: the rules, gnubg's notation and IDs, the cube and match play, features, bear-off and equities.

    games.make("backgammon")                     # cubeless, gammons counted (scoring="winloss": 1 point a game)
    games.make("backgammon", cube="money")       # money play with the doubling cube (Jacoby, beavers)
    games.make("backgammon", match=7)            # a 7-point match (Crawford rule)

The modules, each with one job (none imports another game's package):

- `state`: a position and its moves (the rules), the notation, Position IDs, the cubeless record lines;
- `game`: the cubeless game (options, observations, records, parsing positions);
- `cube`: the cube and match games (`CubeBackgammon`, `CubeState`), their actions and records;
- `matchid`: gnubg's Match ID codec; `equity`: the match equity table and cube equities;
- `features`: hand-crafted input features; `bearoff`: the exact one-sided bear-off database;
- `plays`: the afterstates of many turns at once as arrays; `bitboards`: bit tricks shared with
- `batched`: the numpy engine of N positions (games.batched); `mat`: gnubg's .mat match files.
"""

from __future__ import annotations

from games.backgammon.cube import (
    AWAY_SCALE,
    BEAVER,
    CUBE_WORDS,
    DEFAULT_BEAVERS,
    DEFAULT_JACOBY,
    DOUBLE,
    DROP,
    NUM_CUBE_ACTIONS,
    ROLL,
    TAKE,
    CubeBackgammon,
    CubeState,
    GameResult,
)
from games.backgammon.game import Backgammon
from games.backgammon.state import (
    BAR,
    LETTERS,
    NUM_ACTIONS,
    OPENING_ROLLS,
    PASS,
    REGULAR_ROLLS,
    START,
    START_POSITION_ID,
    TESAURO_UNITS,
    BackgammonState,
    action_id,
    action_source_die,
    decode_position_id,
    encode_position_id,
    format_moves,
    record_play,
    split_games,
)


def make_backgammon(
    scoring: str = "gammons",
    cube: str | None = None,
    match: object = None,
    jacoby: object = None,
    beavers: object = None,
    features: str = "none",
) -> Backgammon:
    """The registry's factory: the cube game for `cube="money"` or `match=N`, else the cubeless one."""
    if cube is None and match is None:
        if jacoby is not None or beavers is not None:
            raise ValueError("backgammon options jacoby and beavers belong to money play: add cube='money'")
        return Backgammon(scoring=scoring, features=features)
    return CubeBackgammon(scoring=scoring, cube=cube, match=match, jacoby=jacoby, beavers=beavers, features=features)


# What the options left out mean (games.spec.options_text prints these as their defaults).
make_backgammon.option_defaults = {  # type: ignore[attr-defined]
    "cube": "none: cubeless",
    "match": "none: no match",
    "jacoby": f"{'true' if DEFAULT_JACOBY else 'false'} with cube=money",
    "beavers": f"{'true' if DEFAULT_BEAVERS else 'false'} with cube=money",
}


__all__ = [
    "AWAY_SCALE",
    "BAR",
    "BEAVER",
    "CUBE_WORDS",
    "DEFAULT_BEAVERS",
    "DEFAULT_JACOBY",
    "DOUBLE",
    "DROP",
    "LETTERS",
    "NUM_ACTIONS",
    "NUM_CUBE_ACTIONS",
    "OPENING_ROLLS",
    "PASS",
    "REGULAR_ROLLS",
    "ROLL",
    "START",
    "START_POSITION_ID",
    "TAKE",
    "TESAURO_UNITS",
    "Backgammon",
    "BackgammonState",
    "CubeBackgammon",
    "CubeState",
    "GameResult",
    "action_id",
    "action_source_die",
    "decode_position_id",
    "encode_position_id",
    "format_moves",
    "make_backgammon",
    "record_play",
    "split_games",
]
