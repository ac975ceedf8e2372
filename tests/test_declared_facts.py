"""Cube and match play are declared: `game.cube` (CubeRules) and `state.cube` (CubeView), never sniffed.

Outside games/backgammon/ (the engine that owns the facts) no code asks `getattr(x, "cube_decision", ...)`
or `hasattr(game, "match_length")`: it reads the declared values, None in a game without the cube. The
first tests read that off the source (an AST walk); the rest check the declared values on hand-traced
positions (point counts, each side in its own frame: X = player 0 moves 24 -> 1).
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

import games
from games.agent import cubeless_only, is_cube_decision, simple_cube_action
from games.backgammon import BEAVER, DOUBLE, DROP, ROLL, TAKE, action_id
from games.base import CubeRules, CubeView, GameResult
from games.testing import random_playout
from selfplay.arena.match import final_facts

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("games", "mcts", "training", "selfplay")
OWNER = "games/backgammon"  # the engine of the cube and match games: it may read its own states' attributes
# Attribute names that are cube or match facts: sniffing any of them with getattr/hasattr is refused.
CUBE_FACTS = frozenset(
    {
        "cube",
        "cube_value",
        "cube_owner",
        "cube_decision",
        "cube_units",
        "cube_limit",
        "double_offered",
        "may_double",
        "match_length",
        "match_score",
        "match_id",
        "score",
        "crawford",
        "post_crawford",
        "game_result",
        "game_number",
        "jacoby",
        "beavers",
        "resigned",
        "resignation",
    }
)


def sniffs_in(source: str, name: str) -> list[str]:
    """'name:line: getattr(..., "fact")' for each getattr/hasattr call in `source` that names a cube or match fact."""
    found = []
    for node in ast.walk(ast.parse(source, filename=name)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
            continue
        if node.func.id not in ("getattr", "hasattr") or len(node.args) < 2:
            continue
        attr = node.args[1]
        if isinstance(attr, ast.Constant) and attr.value in CUBE_FACTS:
            found.append(f"{name}:{node.lineno}: {node.func.id}(..., {attr.value!r})")
    return found


def sniffs(root: Path = ROOT) -> list[str]:
    """Every sniff of a cube or match fact in the four layers' sources under `root`, outside the owning engine."""
    found = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if rel.startswith(OWNER + "/"):
                continue
            found += sniffs_in(path.read_text(encoding="utf-8"), rel)
    return found


def test_no_code_outside_the_engine_sniffs_a_cube_or_match_fact():
    assert sniffs() == [], "read game.cube / state.cube instead of sniffing:\n" + "\n".join(sniffs())


def test_the_checker_catches_a_planted_sniff_and_spares_the_engine_and_other_names(tmp_path):
    planted = (
        "def f(state, game):\n"
        "    d = getattr(state, 'dice', None)  # not a cube fact\n"
        "    if getattr(state, 'cube_decision', None) is not None:\n"
        '        return hasattr(game, "match_length")\n'
        "    return getattr(state.cube, 'value')  # a declared read: getattr of 'value' is not a fact name\n"
    )
    for where in ("selfplay/x.py", "games/backgammon/x.py", "games/other/x.py"):
        (tmp_path / where).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / where).write_text(planted)
    assert sniffs(tmp_path) == [
        "games/other/x.py:3: getattr(..., 'cube_decision')",
        "games/other/x.py:4: hasattr(..., 'match_length')",
        "selfplay/x.py:3: getattr(..., 'cube_decision')",
        "selfplay/x.py:4: hasattr(..., 'match_length')",
    ]


# -- the game's declared rules ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["backgammon", "tictactoe", "checkers"])
def test_a_game_without_the_cube_declares_none_and_so_do_its_states(name):
    game = games.make(name)
    assert game.cube is None and game.initial_state().cube is None
    assert final_facts(game.initial_state()) == {}  # no cube facts stored for its arena games
    assert cubeless_only(game) is None and not is_cube_decision(game.initial_state())


def test_money_play_declares_its_rules_jacoby_and_beavers_as_given():
    rules = games.make("backgammon", cube="money").cube
    assert rules == CubeRules(kind="money", match_length=0, jacoby=True, beavers=True, crawford=False, limit=4096)
    plain = games.make("backgammon", cube="money", jacoby=False, beavers="no").cube
    assert (plain.kind, plain.jacoby, plain.beavers) == ("money", False, False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rules.jacoby = False  # type: ignore[misc]
    assert "money play with the cube" in cubeless_only(games.make("backgammon", cube="money"))


def test_a_match_declares_its_length_and_the_crawford_rule():
    rules = games.make("backgammon", match=5).cube
    assert rules == CubeRules(kind="match", match_length=5, jacoby=False, beavers=False, crawford=True, limit=4096)
    assert games.make("backgammon", match="7").cube.match_length == 7  # a CLI string
    assert "not a match" in cubeless_only(games.make("backgammon", match=5))


# -- the state's declared cube and match facts ------------------------------------------------------

MONEY = games.make("backgammon", cube="money")
MATCH7 = games.make("backgammon", match=7)
LAST = {1: 1}  # X's last checker on its 1-point
O_FAR = {18: 2, 13: 13}  # all of O's checkers far from home: X bearing off wins a gammon
O_HOME = {1: 1}  # O too has one checker left


def bear_off_last(game, opp, **cube):
    """X bears off its last checker (1-point, roll 2-1): the end of the game."""
    return game.from_points(LAST, opp, dice=(2, 1), player=0, **cube).apply(action_id(1, 2))


def test_a_double_shows_the_decision_pending_and_the_take_the_new_cube():
    on_roll = MONEY.from_points(LAST, O_FAR, player=1)  # O on roll, the cube centred: O may double first
    assert on_roll.cube == CubeView(1, None, "double", (0, 0), 0, False, 0, None)
    assert is_cube_decision(on_roll) and simple_cube_action(on_roll) == ROLL
    offered = on_roll.apply(DOUBLE)
    assert (offered.cube.decision, offered.cube.double_offered, offered.cube.value) == ("take", True, 1)
    assert offered.current_player == 0 and simple_cube_action(offered) == TAKE
    taken = offered.apply(TAKE)  # X takes: the cube at 2 is X's, and O, the doubler, rolls
    assert taken.cube == CubeView(2, 0, None, (0, 0), 0, False, 0, None)
    assert not taken.cube.double_offered and taken.is_chance() and not is_cube_decision(taken)
    beaver = offered.apply(BEAVER)  # X takes and redoubles at once: 4, still X's
    assert (beaver.cube.value, beaver.cube.owner, beaver.cube.decision) == (4, 0, None)


def test_a_dropped_double_ends_the_money_game_with_its_result_and_session_score():
    s = MONEY.from_points(LAST, O_FAR, player=0, cube_value=2, cube_owner=0)  # X owns 2 and redoubles; O drops
    end = s.apply(DOUBLE).apply(DROP)
    assert end.is_terminal()
    assert end.cube == CubeView(2, 0, None, (2, 0), 0, False, 0, GameResult(0, 2, "drop", 2))
    assert final_facts(end) == {"cube_value": 2, "score": (2, 0)}


def test_a_match_game_won_shows_the_next_games_score_number_and_the_result():
    nxt = bear_off_last(MATCH7, O_FAR, cube_value=2, cube_owner=1, score=(1, 3))  # a gammon at 2: 4 points
    assert nxt.cube == CubeView(1, None, None, (5, 3), 7, False, 1, GameResult(0, 4, "gammon", 2))
    crawford = bear_off_last(MATCH7, O_HOME, score=(5, 2))  # X reaches 6 = match point: the Crawford game
    assert (crawford.cube.score, crawford.cube.crawford, crawford.cube.game_number) == ((6, 2), True, 1)
    end = bear_off_last(MATCH7, O_FAR, cube_value=2, cube_owner=1, score=(4, 6))  # 8-6: the match is over
    assert end.is_terminal() and end.cube.score == (8, 6) and end.cube.game_result.points == 4


@pytest.mark.parametrize("game", [MONEY, MATCH7], ids=["money", "match"])
def test_the_view_agrees_with_the_engine_along_a_random_game(game):
    states, _ = random_playout(game, seed=3)
    for s in states:
        view = s.cube
        assert view == CubeView(
            s.cube_value, s.cube_owner, s.cube_decision, s.score, game.match_length, s.crawford, s.game_number,
            s.game_result,
        )  # fmt: skip
        assert is_cube_decision(s) == (s.legal_actions() in ([ROLL, DOUBLE], [TAKE, DROP], [TAKE, DROP, BEAVER]))
