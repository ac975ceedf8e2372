"""The backgammon board view for a web board (docs/web.md, "The board view"): points, bar, off, dice, cube, match.

The state holds each side in its own frame (`state.boards[p]`: index 0 = borne off, 1..24 = that player's
points, 25 = the bar); the view is absolute, in player 0's numbering: player 0's point k is "p{k}" and
player 1's point k is "p{25 - k}", so player 0 moves 24 -> 1 and bears off below 1, player 1 moves 1 -> 24.
Square ids: "p1".."p24", "bar0", "bar1", "off0", "off1". An action is one checker moved with one die.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from games.backgammon.state import BAR, PASS
from games.base import as_action

if TYPE_CHECKING:  # annotations only: the game module imports this one
    from games.backgammon.state import BackgammonState


def _square(player: int, index: int) -> str:
    """The absolute id of `player`'s own-frame index (0 = off, 1..24 = its points, 25 = bar)."""
    if index == 0:
        return f"off{player}"
    if index == BAR:
        return f"bar{player}"
    return f"p{index if player == 0 else 25 - index}"


# [mover][action id] = (from id, to id) for the 150 checker moves: id = (source - 1) * 6 + (die - 1),
# source 1..24 or 25 = the bar, landing source - die (0 or below = off), all in the mover's own frame.
_MOVE_SQUARES: tuple[tuple[tuple[str, str], ...], ...] = tuple(
    tuple((_square(p, a // 6 + 1), _square(p, max(a // 6 + 1 - (a % 6 + 1), 0))) for a in range(PASS)) for p in (0, 1)
)


def board_view(state: BackgammonState) -> dict[str, Any]:
    """The view: 24 signed point counts (player 0 > 0), bar, off, the unused dice, the cube and the match."""
    own0, own1 = state.boards
    # Player 0's point i is player 1's point 25 - i; at most one side has checkers there.
    points = [own0[i] - own1[25 - i] for i in range(1, 25)]
    cube = state.cube
    if cube is None:  # the cubeless game
        cube_view = match_view = None
    else:
        cube_view = {"value": cube.value, "owner": cube.owner, "offered": cube.double_offered}
        match_view = (
            {
                "length": cube.match_length,
                "score": list(cube.score),
                "crawford": cube.crawford,
                "game": cube.game_number,
            }
            if cube.match_length
            else None  # money play: its running session score is no match score
        )
    player = state.current_player
    return {
        "kind": "backgammon",
        "points": points,
        "bar": [own0[BAR], own1[BAR]],
        "off": [own0[0], own1[0]],
        # The dice still to be played, higher first, doubles four times: the state keeps no record of
        # the dice already used this turn, so a half-played 6-5 shows [5]; None before the roll.
        "dice": list(state.dice) or None,
        "cube": cube_view,
        "match": match_view,
        "to_move": player if player >= 0 else None,
    }


def action_squares(state: BackgammonState, action: int) -> list[str | None] | None:
    """[from, to] of a legal checker move, e.g. ["p24", "p18"]; None for a roll, PASS or a cube action."""
    action = as_action(action, state)
    player = state.current_player
    if state.is_chance():
        if action not in (o for o, _ in state.chance_outcomes()):
            raise state.illegal(action)
        return None  # a roll moves no checker
    if player < 0 or action not in state.legal_actions():
        raise state.illegal(action)
    if action >= PASS:
        return None  # PASS and the cube actions (ROLL, DOUBLE, TAKE, DROP, BEAVER) move no checker
    return list(_MOVE_SQUARES[player][action])
