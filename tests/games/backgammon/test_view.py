"""Backgammon's board view (docs/web.md, "The board view"): points in player 0's numbering, bar, off, dice, cube, match.

The engine's convention: each side's board is in its own frame (index 0 = borne off, 1..24 = its points,
25 = the bar) and both sides move from their 24-point to their 1-point. The view is absolute, in player 0's
(X's) numbering: X's point k is "p{k}", O's point k is "p{25 - k}"; X's checkers count > 0, O's < 0.
Diagrams show the view, X's numbering, X's home (1-6) bottom right:

    13 14 15 16 17 18 | 19 20 21 22 23 24
    12 11 10  9  8  7 |  6  5  4  3  2  1
"""

import json

import pytest

import games
from games import IllegalActionError
from games.backgammon import BEAVER, DOUBLE, DROP, ROLL, TAKE
from games.spec import make_game
from games.testing import random_playout

GAME = games.make("backgammon")
MONEY = make_game("backgammon,cube=money")
MATCH = make_game("backgammon,match=7")

#   +5  .  .  . -3  . | -5  .  .  .  . +2        p13 p17 p19 p24
#   -5  .  .  . +3  . | +5  .  .  .  . -2        p12 p8  p6  p1
START_POINTS = [-2, 0, 0, 0, 0, 5, 0, 3, 0, 0, 0, -5, 5, 0, 0, 0, -3, 0, -5, 0, 0, 0, 0, 2]


def points(**counts: int) -> list[int]:
    """The 24 `points` of a view from counts given as p6=5, p19=-3 (X > 0, O < 0), every other point empty."""
    out = [0] * 24
    for name, n in counts.items():
        out[int(name[1:]) - 1] = n
    return out


def play(state, text: str):
    """(the squares of the one checker move `text`, the state after it)."""
    (action,) = state.parse_move(text)
    return GAME.action_squares(state, action), state.apply(action)


def test_the_start_has_x_on_24_13_8_6_and_o_mirrored_with_nobody_to_move_before_the_opening_roll():
    assert GAME.board_view(GAME.initial_state()) == {
        "kind": "backgammon",
        "points": START_POINTS,
        "bar": [0, 0],
        "off": [0, 0],
        "dice": None,
        "cube": None,
        "match": None,
        "to_move": None,
    }
    assert START_POINTS == points(p24=2, p13=5, p8=3, p6=5, p1=-2, p12=-5, p17=-3, p19=-5)


def test_a_position_id_is_relative_to_the_player_on_roll_and_the_view_is_not():
    # gnubg's start ID lists the player not on roll first: either player on roll gives the same absolute board.
    for text, mover in (("4HPwATDgc/ABMA X 65", 0), ("4HPwATDgc/ABMA O 65", 1)):
        view = GAME.board_view(GAME.parse_position(text))
        assert (view["points"], view["dice"], view["to_move"]) == (START_POINTS, [6, 5], mover)


def test_x_plays_24_18_13_8_down_its_own_numbering_and_the_dice_still_to_play_shrink():
    state = GAME.initial_state().apply(GAME.roll_outcome(6, 5, opening=True))  # X's 6 beats O's 5
    squares, state = play(state, "24/18")
    assert squares == ["p24", "p18"]
    view = GAME.board_view(state)
    assert (view["points"][24 - 1], view["points"][18 - 1], view["dice"], view["to_move"]) == (1, 1, [5], 0)
    squares, state = play(state, "13/8")
    assert squares == ["p13", "p8"]
    view = GAME.board_view(state)
    assert view["points"] == points(p24=1, p18=1, p13=4, p8=4, p6=5, p1=-2, p12=-5, p17=-3, p19=-5)
    assert (view["dice"], view["to_move"]) == (None, None)  # O's roll comes next: a chance node


def test_o_plays_24_18_13_8_in_its_numbering_which_is_p1_p7_and_p12_p17_on_the_board():
    state = GAME.initial_state().apply(GAME.roll_outcome(5, 6, opening=True))  # O's 6 beats X's 5
    assert GAME.board_view(state)["to_move"] == 1
    squares, state = play(state, "24/18")
    assert squares == ["p1", "p7"]
    squares, state = play(state, "13/8")
    assert squares == ["p12", "p17"]
    #   +5  .  .  . -4  . | -5  .  .  .  . +2
    #   -4  .  .  .  +3 -1| +5  .  .  .  . -1
    assert GAME.board_view(state)["points"] == points(p24=2, p13=5, p8=3, p6=5, p1=-1, p7=-1, p12=-4, p17=-4, p19=-5)


def test_a_hit_puts_the_blot_on_its_owner_s_bar():
    #   +2  .  .  .  .  . | -14 .  .  .  .  .       X: 2 on p13, 13 on p6; O: 14 on its 6 (p19),
    #    .  .  .  .  .  -1| +13 .  .  .  .  .       a blot on its 18 (p7). X rolls 6-5.
    state = GAME.from_points({13: 2, 6: 13}, {18: 1, 6: 14}, dice=(6, 5), player=0)
    assert GAME.board_view(state)["points"] == points(p13=2, p7=-1, p6=13, p19=-14)
    squares, state = play(state, "13/7*")
    assert squares == ["p13", "p7"]
    view = GAME.board_view(state)
    assert view["points"] == points(p13=1, p7=1, p6=13, p19=-14)
    assert (view["bar"], view["off"], view["dice"], view["to_move"]) == ([0, 1], [0, 0], [5], 0)


def test_a_checker_on_the_bar_enters_in_the_opponent_s_home_board():
    # O has one checker on the bar and 14 on its 6 (p19); X has 15 on p6. O rolls 3-1: it must enter
    # first, on its 22 (p3) with the 3 or its 24 (p1) with the 1.
    state = GAME.from_points({25: 1, 6: 14}, {6: 15}, dice=(3, 1), player=1)
    view = GAME.board_view(state)
    assert (view["points"], view["bar"], view["to_move"]) == (points(p6=15, p19=-14), [0, 1], 1)
    assert sorted(GAME.action_squares(state, a) for a in state.legal_actions()) == [["bar1", "p1"], ["bar1", "p3"]]
    squares, state = play(state, "bar/22")
    assert squares == ["bar1", "p3"]
    assert GAME.board_view(state)["bar"] == [0, 0] and GAME.board_view(state)["points"][3 - 1] == -1


def test_bearing_off_moves_a_checker_to_its_owner_s_off_tray():
    #    .  .  .  .  .  . | -3  .  .  .  .  .       O: 3 on its 6 (p19), 12 off
    #    .  .  .  .  .  . |  .  . +1  . +2  .       X: 1 on p4, 2 on p2, 12 off; X rolls 4-2
    state = GAME.from_points({4: 1, 2: 2}, {6: 3}, dice=(4, 2), player=0)
    view = GAME.board_view(state)
    assert (view["points"], view["off"]) == (points(p4=1, p2=2, p19=-3), [12, 12])
    moves = sorted(GAME.action_squares(state, a) for a in state.legal_actions())
    assert moves == [["p2", "off0"], ["p4", "off0"], ["p4", "p2"]]  # 4/off, 4/2, 2/off
    squares, state = play(state, "4/off")
    assert squares == ["p4", "off0"]
    assert GAME.board_view(state)["off"] == [13, 12]
    # O bears off from its 6-point, which is p19
    o_state = GAME.from_points({6: 3}, {4: 1, 2: 2}, dice=(6, 1), player=1)
    assert play(o_state, "6/off")[0] == ["p19", "off1"]


def test_bearing_off_the_last_checker_ends_the_game_with_nobody_to_move():
    state = GAME.from_points({1: 1}, {6: 15}, dice=(2, 1), player=0)
    (squares, end) = GAME.action_squares(state, state.legal_actions()[0]), state.apply(state.legal_actions()[0])
    assert squares == ["p1", "off0"]
    view = GAME.board_view(end)
    assert (view["points"], view["off"], view["dice"], view["to_move"]) == (points(p19=-15), [15, 0], None, None)
    with pytest.raises(IllegalActionError):
        GAME.action_squares(end, 0)


def test_a_roll_is_no_checker_move():
    state = GAME.initial_state()
    assert all(GAME.action_squares(state, outcome) is None for outcome, _ in state.chance_outcomes())


def test_money_play_shows_the_cube_through_double_take_and_beaver_and_cube_actions_have_no_squares():
    # X on roll with the cube centred: X's decision first (roll or double), before any dice.
    state = MONEY.from_points({6: 15}, {6: 15}, player=0)
    view = MONEY.board_view(state)
    assert (view["cube"], view["match"], view["dice"], view["to_move"]) == (
        {"value": 1, "owner": None, "offered": False},
        None,
        None,
        0,
    )
    assert state.legal_actions() == [ROLL, DOUBLE]
    assert MONEY.action_squares(state, ROLL) is None and MONEY.action_squares(state, DOUBLE) is None
    offered = state.apply(DOUBLE)
    view = MONEY.board_view(offered)
    assert (view["cube"], view["to_move"]) == ({"value": 1, "owner": None, "offered": True}, 1)  # O answers
    assert offered.legal_actions() == [TAKE, DROP, BEAVER]
    assert all(MONEY.action_squares(offered, a) is None for a in offered.legal_actions())
    taken = offered.apply(TAKE)  # the taker owns the cube at 2; then X rolls
    assert MONEY.board_view(taken)["cube"] == {"value": 2, "owner": 1, "offered": False}
    assert MONEY.board_view(taken)["to_move"] is None
    beavered = offered.apply(BEAVER)  # O takes and redoubles at once: 4, O keeps it
    assert MONEY.board_view(beavered)["cube"] == {"value": 4, "owner": 1, "offered": False}
    dropped = offered.apply(DROP)  # money play is one game: X wins it, nobody moves on
    assert MONEY.board_view(dropped)["to_move"] is None
    with pytest.raises(IllegalActionError):
        MONEY.action_squares(offered, DOUBLE)


def test_a_match_shows_gnubg_s_score_and_a_dropped_double_starts_the_next_game():
    # gnubg 1.07: new match 7; set score 2 3; set turn 0 (X on roll, no dice); double  ->  Match ID MBngACAAGAAE
    state = MATCH.parse_position("4HPwATDgc/ABMA:MBngACAAGAAE")
    assert MATCH.board_view(state) == {
        "kind": "backgammon",
        "points": START_POINTS,
        "bar": [0, 0],
        "off": [0, 0],
        "dice": None,
        "cube": {"value": 1, "owner": None, "offered": True},
        "match": {"length": 7, "score": [2, 3], "crawford": False, "game": 0},
        "to_move": 1,
    }
    # O drops: X wins 1 point (gnubg: score 3-3); the next game opens, cube centred, nobody to move yet.
    view = MATCH.board_view(state.apply(DROP))
    assert view["match"] == {"length": 7, "score": [3, 3], "crawford": False, "game": 1}
    assert (view["cube"], view["points"], view["to_move"]) == (
        {"value": 1, "owner": None, "offered": False},
        START_POINTS,
        None,
    )


def test_the_game_after_a_player_first_reaches_match_point_is_the_crawford_game():
    state = MATCH.from_points({6: 15}, {6: 15}, player=0, score=(5, 3))
    view = MATCH.board_view(state.apply(DOUBLE).apply(DROP))  # X 6-3: one point from 7
    assert view["match"] == {"length": 7, "score": [6, 3], "crawford": True, "game": 1}


@pytest.mark.parametrize("spec", ["backgammon", "backgammon,cube=money", "backgammon,match=3"])
def test_every_legal_checker_move_of_random_games_leaves_a_mover_s_checker_for_an_open_point(spec):
    game = make_game(spec)
    checked = 0
    for seed in range(6):
        states, _ = random_playout(game, seed)
        for state in states:
            view = game.board_view(state)
            assert json.loads(json.dumps(view)) == view
            # 15 checkers a side: on the points, the bar and off
            assert sum(n for n in view["points"] if n > 0) + view["bar"][0] + view["off"][0] == 15
            assert -sum(n for n in view["points"] if n < 0) + view["bar"][1] + view["off"][1] == 15
            if state.is_chance() or state.is_terminal():
                continue
            me = view["to_move"]
            sign = 1 if me == 0 else -1
            for a in state.legal_actions():
                squares = game.action_squares(state, a)
                if squares is None:  # pass or a cube action
                    continue
                source, target = squares
                checked += 1
                if source.startswith("bar"):
                    assert source == f"bar{me}" and view["bar"][me] > 0
                else:
                    assert sign * view["points"][int(source[1:]) - 1] > 0
                    assert view["bar"][me] == 0  # a checker on the bar enters first
                if target.startswith("off"):
                    assert target == f"off{me}"
                else:
                    assert sign * view["points"][int(target[1:]) - 1] >= -1  # never onto two or more of the opponent
                    if source.startswith("p"):  # X moves down its numbering, O up
                        assert sign * (int(source[1:]) - int(target[1:])) in range(1, 7)
    assert checked > 1000
