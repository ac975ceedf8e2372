"""gnubg 1.07's Match ID: the 12-character key of a backgammon match state, its fields and codec.

66 bits, little-endian bytes, base64 without padding: cube log2 (4 bits), cube owner (2: player 0, 1,
or 3 = centred), player on roll (1), Crawford (1), game state (3: 0 none, 1 playing, 2 over,
3 resigned, 4 dropped), turn (1: who decides), double offered (1), resignation (2), die 1 (3), die 2
(3), match length (15, 0 = money), score of player 0 (15), score of player 1 (15), and bit 66: the
Jacoby rule off (gnubg's matchid.c; the manual's layout leaves it out). Our player i is gnubg's player i.
The states that write and read it are in `games.backgammon.cube`.
"""

from __future__ import annotations

import base64
import re
from typing import NamedTuple

CUBE_LIMIT = 4096  # the highest cube value (gnubg's MAX_CUBE): a double or beaver may not pass it
MID_RE = re.compile(r"^[A-Za-z0-9+/]{12}$")
GAME_NONE, GAME_PLAYING, GAME_OVER, GAME_RESIGNED, GAME_DROP = range(5)


class MatchIdFields(NamedTuple):
    """The fields of a gnubg Match ID, as gnubg names them (players are gnubg's 0 and 1 = ours)."""

    cube_value: int
    cube_owner: int | None  # None: centred
    player_on_roll: int  # fMove: who rolls (or has rolled) the dice
    crawford: bool
    game_state: int  # GAME_NONE, GAME_PLAYING, GAME_OVER, GAME_RESIGNED, GAME_DROP
    turn: int  # fTurn: who is to decide (the opponent of the player on roll while a double is offered)
    double_offered: bool
    resignation: int  # 0 none, 1 single, 2 gammon, 3 backgammon
    dice: tuple[int, int]  # (0, 0) before the roll
    match_length: int  # 0 for money
    score: tuple[int, int]
    jacoby: bool  # gnubg's fJacoby (bit 66 holds its negation; gnubg writes it off in matches)


_LAYOUT = (  # (field, bits) in gnubg's order, least significant bit first
    ("cube", 4),
    ("owner", 2),
    ("on_roll", 1),
    ("crawford", 1),
    ("state", 3),
    ("turn", 1),
    ("doubled", 1),
    ("resign", 2),
    ("die1", 3),
    ("die2", 3),
    ("length", 15),
    ("score0", 15),
    ("score1", 15),
    ("no_jacoby", 1),
)


def encode_match_id(f: MatchIdFields) -> str:
    """The 12-character gnubg Match ID of the fields."""
    values = {
        "cube": f.cube_value.bit_length() - 1,
        "owner": 3 if f.cube_owner is None else f.cube_owner,
        "on_roll": f.player_on_roll,
        "crawford": int(f.crawford),
        "state": f.game_state,
        "turn": f.turn,
        "doubled": int(f.double_offered),
        "resign": f.resignation,
        "die1": f.dice[0],
        "die2": f.dice[1],
        "length": f.match_length,
        "score0": f.score[0],
        "score1": f.score[1],
        "no_jacoby": int(not f.jacoby),
    }
    key, shift = 0, 0
    for name, bits in _LAYOUT:
        v = values[name]
        if not 0 <= v < 1 << bits:
            raise ValueError(f"Match ID field {name} = {v} does not fit in {bits} bits")
        key |= v << shift
        shift += bits
    return base64.b64encode(key.to_bytes(9, "little")).decode("ascii")


def decode_match_id(mid: str) -> MatchIdFields:
    """The fields of a gnubg Match ID; ValueError naming what is wrong."""
    if not isinstance(mid, str) or not MID_RE.match(mid.strip()):
        raise ValueError(f"invalid Match ID {mid!r}: expected 12 base64 characters such as 'cAkAAAAAAAAA'")
    key = int.from_bytes(base64.b64decode(mid.strip()), "little")
    v: dict[str, int] = {}
    for name, bits in _LAYOUT:
        v[name] = key & ((1 << bits) - 1)
        key >>= bits
    if key:
        raise ValueError(f"invalid Match ID {mid!r}: stray bits after the Jacoby flag")
    bad = ""
    if v["owner"] == 2:
        bad = "cube owner 2 (0, 1 or 3 = centred)"
    elif v["state"] > GAME_DROP:
        bad = f"game state {v['state']} (0-4)"
    elif v["die1"] > 6 or v["die2"] > 6:
        bad = f"dice {v['die1']}-{v['die2']}"
    elif v["length"] and max(v["score0"], v["score1"]) > v["length"] + 3 * CUBE_LIMIT:
        bad = "a score beyond the match"
    if bad:
        raise ValueError(f"invalid Match ID {mid!r}: {bad}")
    return MatchIdFields(
        cube_value=1 << v["cube"],
        cube_owner=None if v["owner"] == 3 else v["owner"],
        player_on_roll=v["on_roll"],
        crawford=bool(v["crawford"]),
        game_state=v["state"],
        turn=v["turn"],
        double_offered=bool(v["doubled"]),
        resignation=v["resign"],
        dice=(v["die1"], v["die2"]),
        match_length=v["length"],
        score=(v["score0"], v["score1"]),
        jacoby=not v["no_jacoby"],
    )


__all__ = [
    "CUBE_LIMIT",
    "GAME_DROP",
    "GAME_NONE",
    "GAME_OVER",
    "GAME_PLAYING",
    "GAME_RESIGNED",
    "MID_RE",
    "MatchIdFields",
    "decode_match_id",
    "encode_match_id",
]
