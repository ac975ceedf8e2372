"""Backgammon rules against hand-traced positions (boards drawn as `str(state)` prints them).

Every board below is from the view of X (player 0), who is on roll: X moves from 24 towards 1.
"""

import numpy as np
import pytest

import games
from games.backgammon import (
    PASS,
    START_POSITION_ID,
    Backgammon,
    action_id,
    decode_position_id,
    encode_position_id,
)
from games.testing import random_playout

G = games.make("backgammon")
# A far-away opponent for positions where only X's checkers matter.
AWAY = {20: 5, 17: 3, 8: 5, 10: 2}


def pos(own, opp, dice, player=0):
    return G.from_points(own, opp, dice=dice, player=player)


def texts(state):
    return [state.action_to_string(a) for a in state.legal_actions()]


def plays(state):
    return sorted(state.format_play(t.actions) for t in state.plays())


# gnubg's distinct-play counts from the standard start, per roll (low die first).
START_COUNTS = {
    "11": 42, "12": 15, "13": 16, "14": 14, "15": 8, "16": 10, "22": 75, "23": 17, "24": 18, "25": 8, "26": 14,
    "33": 73, "34": 17, "35": 9, "36": 14, "44": 52, "45": 9, "46": 14, "55": 4, "56": 7, "66": 11,
}  # fmt: skip


def test_distinct_plays_from_the_start_match_gnubg_for_every_roll():
    counts = {}
    for roll in START_COUNTS:
        state = G.from_position_id(START_POSITION_ID, dice=(int(roll[0]), int(roll[1])))
        counts[roll] = len(games.turns(state, distinct=True))
        assert {t.afterstate.key() for t in state.plays()} == {
            t.afterstate.key() for t in games.turns(state, distinct=True)
        }
    assert counts == START_COUNTS
    assert sum(counts.values()) == 447


def test_larger_die_forced_when_only_one_die_can_be_played():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | O                |   |             O  X |
    #  | O                |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            13    |
    #  |                  |BAR|                  |
    #  |                  |   |               14 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0
    # 6-5: 24/18 or 24/19 alone, but 18/13 and 19/13 are blocked: the 6 must be played.
    state = pos({24: 1, 1: 14}, {12: 2, 2: 13}, (6, 5))
    assert state.legal_actions() == [action_id(24, 6)]
    after = state.apply(action_id(24, 6))
    assert after.is_chance() and after.turn == 1  # the 5 is forfeited


def test_only_the_smaller_die_playable():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | O              O |   |             O  X |
    #  | O              O |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            11    |
    #  |                  |BAR|                  |
    #  |                  |   |               14 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0
    # 6-5: 24/18 is blocked, 24/19 is open and then 19/13 is blocked: play the 5 only.
    state = pos({24: 1, 1: 14}, {7: 2, 12: 2, 2: 11}, (6, 5))
    assert texts(state) == ["24/19"]
    assert state.apply(action_id(24, 5)).is_chance()


def test_both_dice_usable_only_in_one_order():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   | O           O  X |
    #  |                  |   | O           O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            13    |
    #  |                  |BAR|                  |
    #  |                  |   |               14 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0
    # 6-5 with 19 blocked: 24/18/13 uses both dice; the 5 first is impossible.
    state = pos({24: 1, 1: 14}, {6: 2, 2: 13}, (6, 5))
    assert texts(state) == ["24/18"]
    mid = state.apply(action_id(24, 6))
    assert mid.current_player == 0 and mid.dice == (5,) and texts(mid) == ["18/13"]
    assert plays(state) == ["24/13"]


def test_a_playable_die_is_illegal_when_it_would_waste_the_other():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | O                |   |             O  X |
    #  | O                |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            11    |
    #  |                  |BAR|                  |
    #  |                  |   |               13 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |       O        X |
    #  |       X          |   |       O        X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0
    # 6-5: 24/19 alone is possible, but then no 6 plays (19/13 and 10/4 are blocked), while
    # 24/18 10/5 uses both dice. So 24/19 is not a legal first move.
    state = pos({24: 1, 10: 1, 1: 13}, {12: 2, 21: 2, 2: 11}, (6, 5))
    assert state.legal_actions() == sorted([action_id(24, 6), action_id(10, 5)])
    with pytest.raises(games.IllegalActionError, match="legal actions are"):
        state.apply(action_id(24, 5))
    assert plays(state) == ["24/18 10/5"]


def test_doubles_partly_playable():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   |             O  X |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            13    |
    #  |                  |BAR|                  |
    #  |                  |   |               14 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |          O       |   |                X |
    #  |          O       |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0
    # 5-5: 24/19/14, then 14/9 is blocked: two of the four 5s are played.
    state = pos({24: 1, 1: 14}, {16: 2, 2: 13}, (5, 5))
    assert state.dice == (5, 5, 5, 5) and texts(state) == ["24/19"]
    mid = state.apply(action_id(24, 5))
    assert mid.current_player == 0 and mid.dice == (5, 5, 5)
    assert mid.apply(action_id(19, 5)).is_chance()
    assert plays(state) == ["24/14"]


def test_checkers_on_the_bar_enter_first():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | X     O     O    |   |                  |
    #  | X     O     O    |   |                  |
    #  | X           O    |   |                  |
    #  | X           O    |   |                  |
    #  | X           O    |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |    O           9 |
    #  |                  |   |    O           X |
    #  |             O    |   |    O           X |
    #  |             O    |   |    O           X |
    #  |             O    |   |    O           X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 1 O 0   off X 0 O 0
    # 6-1 with one on the bar: only entering moves are legal (bar/24 with the 1, bar/19 with the 6).
    state = pos({25: 1, 13: 5, 1: 9}, AWAY, (6, 1))
    assert state.legal_actions() == [action_id(25, 1), action_id(25, 6)]
    assert texts(state) == ["bar/24", "bar/19"]
    assert plays(state) == ["bar/18", "bar/19 13/12", "bar/24 13/7"]


def test_two_on_the_bar_with_one_entry_point():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   | O  O  O     O  O |
    #  |                  |   | O  O  O     O  O |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  | O                |   |13                |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 2 O 0   off X 0 O 0
    # 6-3: only the 22-point is open; one checker enters with the 3, the other stays, the 6 is lost.
    state = pos({25: 2, 6: 13}, {6: 2, 1: 2, 2: 2, 4: 2, 5: 2, 13: 5}, (6, 3))
    assert texts(state) == ["bar/22"]
    after = state.apply(action_id(25, 3))
    assert after.is_chance() and after.boards[0][25] == 1 and after.boards[0][22] == 1


def test_closed_board_means_pass():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   | O  O  O  O  O  O |
    #  |                  |   | O  O  O  O  O  O |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |14                |
    #  |                  |   | X                |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 1 O 0   off X 0 O 0
    # X is on the bar against a six-point prime: the only action is PASS, a turn of one action.
    state = pos({25: 1, 6: 14}, {1: 2, 2: 2, 3: 2, 4: 2, 5: 2, 6: 2, 13: 3}, (6, 5))
    assert state.legal_actions() == [PASS] and texts(state) == ["pass"]
    (turn,) = games.turns(state)
    assert turn.actions == (PASS,) and turn.afterstate.is_chance() and turn.afterstate.turn == 1
    assert turn.afterstate.boards == state.boards
    assert state.parse_move("pass") == [PASS]


def test_bearing_off_with_a_higher_die_from_the_highest_point():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |       O     O    |   |                  |
    #  |       O     O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |    O             |
    #  |                  |   |    O             |
    #  |             O    |   |    O             |
    #  |             O    |   |    O             |
    #  |             O    |   |    O  X     X  X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 12 O 0
    # 6-5, highest checker on 4: either die bears it off; then the other die bears off the 2.
    state = pos({4: 1, 2: 1, 1: 1}, AWAY, (6, 5))
    assert state.legal_actions() == [action_id(4, 5), action_id(4, 6)]
    assert texts(state) == ["4/off", "4/off[6]"]
    assert state.parse_move("4/off") == [action_id(4, 5)]
    assert state.parse_move("4/off[6]") == [action_id(4, 6)]
    assert plays(state) == ["4/off 2/off"]


def test_no_bearing_off_with_a_higher_die_while_a_higher_point_is_occupied():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |       O     O    |   |                  |
    #  |       O     O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |    O             |
    #  |                  |   |    O             |
    #  |             O    |   |    O             |
    #  |             O    |   |    O             |
    #  |             O    |   | X  O        X  X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 12 O 0
    # 6-3: 2/off with the 3 is illegal while the 6-point is occupied; after 6/off it is legal.
    state = pos({6: 1, 2: 1, 1: 1}, AWAY, (6, 3))
    assert action_id(2, 3) not in state.legal_actions()
    assert texts(state) == ["6/3", "6/off"]
    assert action_id(2, 3) in state.apply(action_id(6, 6)).legal_actions()
    assert plays(state) == ["6/off", "6/off 2/off"]


def test_no_bearing_off_while_a_checker_is_outside():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |       O     O    |   |                  |
    #  |       O     O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |             O    |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |    O             |
    #  |                  |   |    O             |
    #  |             O    |   |    O             |
    #  |             O    |   |    O     X       |
    #  |             O  X |   |    O     X       |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 12 O 0
    # 6-4 with a checker on the 7: no bearing off until it is home; 7/1 then 3/off, or 7/3/off.
    state = pos({7: 1, 3: 2}, AWAY, (6, 4))
    assert texts(state) == ["7/3", "7/1"]
    assert plays(state) == ["7/1 3/off", "7/off"]


def test_backgammon_payoff():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  |14                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 1   off X 14 O 0
    # X bears off its last checker; O has borne off none and has a checker on the bar: 3 points.
    end = pos({1: 1}, {25: 1, 13: 14}, (1, 1)).apply(action_id(1, 1))
    assert end.is_terminal() and end.winner() == 0 and end.points() == 3
    assert end.returns() == (3.0, -3.0)
    # in X's home board (O's 19..24) counts as well
    assert pos({1: 1}, {20: 1, 13: 14}, (1, 1)).apply(action_id(1, 1)).points() == 3


def test_gammon_payoff_and_winloss_scoring():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  |15                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                  |
    #  | O                |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 14 O 0
    # O has borne off none and nothing in X's home or on the bar: a gammon, 2 points.
    end = pos({1: 1}, {13: 15}, (1, 1)).apply(action_id(1, 1))
    assert end.points() == 2 and end.returns() == (2.0, -2.0)
    winloss = games.make("backgammon", scoring="winloss")
    assert winloss.max_payoff == 1.0 and G.max_payoff == 3.0
    end = winloss.from_points({1: 1}, {13: 15}, dice=(1, 1)).apply(action_id(1, 1))
    assert end.returns() == (1.0, -1.0)


def test_single_game_payoff_and_player_1_winning():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   | O                |
    #  |                  |   | O                |
    #  |                  |   | O                |
    #  |                  |   | O                |
    #  |                  |   |14                |
    #  |                  |BAR|                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 14 O 1
    # O has borne off one checker: a single game. Here O (player 1) is the one bearing off.
    end = pos({1: 1}, {6: 14}, (1, 1), player=1).apply(action_id(1, 1))
    assert end.winner() == 1 and end.points() == 1 and end.returns() == (-1.0, 1.0)


def test_opening_roll_is_30_ordered_non_doubles_and_the_higher_die_moves():
    state = G.initial_state()
    outcomes = state.chance_outcomes()
    assert state.is_chance() and len(outcomes) == 30
    assert all(p == pytest.approx(1 / 30) for _, p in outcomes)
    assert all(G.outcome_dice(o)[0] != G.outcome_dice(o)[1] for o, _ in outcomes)
    x3o1 = state.apply(Backgammon.roll_outcome(3, 1, opening=True))
    assert x3o1.current_player == 0 and x3o1.dice == (3, 1)
    x1o3 = state.apply(Backgammon.roll_outcome(1, 3, opening=True))
    assert x1o3.current_player == 1 and x1o3.dice == (3, 1)
    assert state.action_to_string(Backgammon.roll_outcome(1, 3, opening=True)) == "opening X1 O3"


def test_later_rolls_are_21_with_doubles_half_as_likely():
    state = G.from_position_id(START_POSITION_ID, player=1)
    outcomes = dict(state.chance_outcomes())
    assert len(outcomes) == 21 and sum(outcomes.values()) == pytest.approx(1.0)
    assert outcomes[G.roll_outcome(6, 6)] == pytest.approx(1 / 36)
    assert outcomes[G.roll_outcome(1, 6)] == pytest.approx(1 / 18)
    assert G.roll_outcome(1, 6) == G.roll_outcome(6, 1)
    after = state.apply(G.roll_outcome(2, 2))
    assert after.current_player == 1 and after.dice == (2, 2, 2, 2)
    assert state.action_to_string(G.roll_outcome(5, 2)) == "5-2"
    with pytest.raises(games.IllegalActionError):
        state.apply(6 * (1 - 1) + (6 - 1))  # the low-die-first id of 1-6 is not an outcome


def test_position_id_of_the_start_and_an_asymmetric_position():
    assert G.initial_state().position_id() == START_POSITION_ID
    state = G.from_position_id("/38AAAAKAAAAAA")
    me, opp = state.boards[0], state.boards[1]
    assert me[3] == 1 and me[2] == 1 and me[0] == 13 and sum(me[1:]) == 2
    assert opp[1] == 15 and opp[0] == 0
    assert state.position_id() == "/38AAAAKAAAAAA"
    # the same position with player 1 on roll
    assert G.from_position_id("/38AAAAKAAAAAA", player=1).boards == (opp, me)
    assert encode_position_id(me, opp) == "/38AAAAKAAAAAA"


def test_position_id_round_trips_on_random_games():
    states, _ = random_playout(G, seed=3)
    for s in states[1:]:
        if s.turn in (0, 1) and not s.is_terminal():
            back = G.from_position_id(s.position_id(), player=s.turn)
            assert back.boards == s.boards


@pytest.mark.parametrize(
    "pid, why",
    [
        ("4HPwATDgc/AB", "14 base64"),
        ("4HPwATDgc/AB!A", "14 base64"),
        ("//////////////", "ends before"),
        ("AAAAAAAAAAAAAA", "borne off all"),
        ("4HPwATDgc/ABMB", "stray bits"),
    ],
)
def test_bad_position_ids_raise_value_error_naming_them(pid, why):
    with pytest.raises(ValueError, match=why) as err:
        decode_position_id(pid)
    assert pid in str(err.value)


def test_notation_parses_whole_plays_and_rejects_bad_text():
    start = G.from_position_id(START_POSITION_ID, dice=(6, 5))
    assert start.parse_move("24/13") in ([action_id(24, 6), action_id(18, 5)], [action_id(24, 5), action_id(19, 6)])
    three_one = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    actions = three_one.parse_move("8/5 6/5")
    assert sorted(actions) == sorted([action_id(8, 3), action_id(6, 1)])
    assert three_one.format_play(actions) == "8/5 6/5"
    assert three_one.parse_move("6/5") == [action_id(6, 1)]
    fours = G.from_position_id(START_POSITION_ID, dice=(4, 4))
    doubled = fours.parse_move("24/20(2) 13/9(2)")
    assert len(doubled) == 4 and fours.format_play(doubled) == "24/20(2) 13/9(2)"
    with pytest.raises(games.NotationError, match="24/18 13/11"):
        three_one.parse_move("eight to five")
    with pytest.raises(games.IllegalActionError):
        three_one.parse_move("24/18")


def test_hit_marks_and_hitting_on_the_way():
    # X: a checker on 24 and 14 on 6; O: a blot on X's 18 (O's 7), the rest on O's 3 (X's 22).
    # 6-5: 24/18*/13 hits on the way, 24/13 (via 19) does not.
    state = pos({24: 1, 6: 14}, {7: 1, 3: 14}, (6, 5))
    assert texts(state) == ["6/1", "24/19", "24/18*"]
    assert plays(state) == ["24/13", "24/18* 6/1", "24/18*/13"]
    hit = state.parse_move("24/18*/13")
    after = games.apply_all(state, hit)
    assert after.boards[1][25] == 1
    quiet = games.apply_all(state, state.parse_move("24/13"))
    assert quiet.boards[1][25] == 0


def test_observation_is_tesauros_encoding_from_the_viewers_side():
    state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    obs = state.observation(0)
    assert obs.shape == (204,) and obs.dtype == np.float32
    # own 24-point: 2 checkers -> units 92..95 = 1, 1, 0, 0; own 6-point: 5 -> 20..23 = 1, 1, 1, 1
    assert obs[92:96].tolist() == [1, 1, 0, 0] and obs[20:24].tolist() == [1, 1, 1, 1]
    # the opponent's 13-point (its own frame): 5 checkers
    assert obs[96 + 48 : 96 + 52].tolist() == [1, 1, 1, 1]
    assert obs[192:198].tolist() == [0, 0, 0, 0, 1, 0]  # no bar, none off, own turn
    assert obs[198:].tolist() == [1, 0, 1, 0, 0, 0]  # unused dice: a 1 and a 3
    assert state.observation(1)[196:198].tolist() == [0, 1]
    after = games.turns(state)[0].afterstate
    assert after.afterstate_features().tolist() == after.observation(0)[:198].tolist()
    assert after.observation(0)[198:].sum() == 0
    # n > 3 on a point: (n - 3) / 2; eight checkers on the 1-point
    assert pos({1: 8}, AWAY, (2, 1)).observation(0)[0:4].tolist() == [1, 1, 1, 2.5]


def test_errors_for_illegal_actions_and_options():
    state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    with pytest.raises(games.IllegalActionError, match="8/5"):
        state.apply(PASS)
    with pytest.raises(ValueError, match="scoring"):
        games.make("backgammon", scoring="cube")
    with pytest.raises(ValueError, match="dice"):
        G.from_position_id(START_POSITION_ID, dice=(0, 7))


def test_positions_plays_and_results_in_words():
    state = G.parse_position(f"{START_POSITION_ID} O 31")
    assert state.current_player == 1 and state.dice == (3, 1)
    assert state.turn_to_string(state.parse_move("8/5 6/5")) == "8/5 6/5"
    assert G.parse_position(START_POSITION_ID).is_chance()
    with pytest.raises(games.NotationError, match="Position ID"):
        G.parse_position("4HPwATDgc/ABMA Z")
    end = pos({1: 1}, {13: 15}, (1, 1)).apply(action_id(1, 1))
    assert end.result_text() == "X wins (gammon, 2 points)"
    # render(viewer) turns the board: O's 24-point checkers sit on X's 1-point
    lines = state.render(viewer=0).splitlines()
    assert lines[0].startswith(" +13-14") and lines[11].endswith("O |")
    assert "O (player 1) to move, dice 3-1" in str(state)


def test_fast_plays_have_the_afterstates_of_stepwise_turns_on_random_games():
    # plays() (the direct generator the gnubg oracle checks) against turns() (built from
    # legal_actions/apply step by step), at every decision of three random games, mid-turn too.
    for seed in range(3):
        states, _ = random_playout(G, seed=seed)
        for s in states:
            if s.current_player in (0, 1):
                fast = {t.afterstate.key() for t in s.plays()}
                assert fast == {t.afterstate.key() for t in games.turns(s, distinct=True)}


# --- refused plays, in the game's words ---------------------------------------------------


def refusal(state, text):
    with pytest.raises(games.IllegalActionError) as err:
        state.parse_move(text)
    return str(err.value)


def test_a_move_from_an_empty_point_or_off_the_dice_is_refused_in_words():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | X           O    |   | O              X |
    #  | X           O    |   | O              X |
    #  | X           O    |   | O                |
    #  | X                |   | O                |
    #  | X                |   | O                |
    #  |                  |BAR|                  |
    #  | O                |   | X                |
    #  | O                |   | X                |
    #  | O           X    |   | X                |
    #  | O           X    |   | X              O |
    #  | O           X    |   | X              O |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0   pips X 167 O 167
    # The start, 6-3: nothing stands on 12; 13/9 would take a 4; 24/18 13/7 takes two 6s.
    state = G.from_position_id(START_POSITION_ID, dice=(6, 3))
    assert refusal(state, "12/6") == "no checker of yours on 12"
    assert refusal(state, "13/9") == "the dice are 6-3: 13/9 uses a 4"
    assert refusal(state, "24/18 13/7") == "the dice are 6-3: 13/7 needs another 6"
    assert refusal(state, "13/7(3)") == "the dice are 6-3: 13/7 needs another 6"
    assert refusal(state, "6/off") == "you cannot bear off until all your checkers are home"
    assert refusal(state, "pass") == "you cannot pass when you can move"
    assert refusal(state.apply(action_id(24, 6)), "13/7") == "the die left is 3: 13/7 uses a 6"


def test_a_move_onto_a_held_point_is_refused_naming_the_holder():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | X                |   |                O |
    #  | X                |   |                O |
    #  |                  |   |                O |
    #  |                  |   |                O |
    #  |                  |   |               13 |
    #  |                  |BAR|                  |
    #  |                  |   |13                |
    #  |                  |   | X                |
    #  |                  |   | X                |
    #  |    O             |   | X                |
    #  |    O             |   | X                |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0   pips X 104 O 41
    # 2-1: O holds X's 11, so 13/11 is blocked, directly or by 13/12/11; 13/10 is open.
    state = pos({13: 2, 6: 13}, {14: 2, 1: 13}, (2, 1))
    assert refusal(state, "13/11") == "13/11 is blocked (O holds 11)"
    assert refusal(state, "13/12/11") == "12/11 is blocked (O holds 11)"
    assert len(state.parse_move("13/10")) == 2


def test_a_checker_on_the_bar_must_enter_first():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | X                |   |                O |
    #  | X                |   |                O |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |12 13             |
    #  |                  |   | X  O             |
    #  |                  |   | X  O             |
    #  |                  |   | X  O             |
    #  |                  |   | X  O             |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 1 O 0   off X 0 O 0   pips X 123 O 262
    # 3-1 with X on the bar: O holds X's 24, so the checker enters with the 3 (bar/22) first.
    state = pos({25: 1, 13: 2, 6: 12}, {1: 2, 20: 13}, (3, 1))
    assert refusal(state, "13/10 13/12") == "you have a checker on the bar: enter it first (bar/22)"
    assert refusal(state, "bar/24 6/3") == "bar/24 is blocked (O holds 24)"
    assert len(state.parse_move("bar/22 13/12")) == 2
    two = pos({25: 2, 13: 1, 6: 12}, {1: 2, 20: 13}, (3, 1))
    assert refusal(two, "bar/22 13/12") == "you have 2 checkers on the bar: enter them first (bar/22)"
    shut = pos({25: 1, 6: 14}, {1: 2, 3: 2, 20: 11}, (3, 1))  # O holds 24 and 22 as well
    assert refusal(shut, "6/3 6/5") == "you have a checker on the bar and no entry point is open: the turn passes"


def test_a_bear_off_with_a_larger_die_needs_the_highest_point():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |   |                  |
    #  |                  |BAR|                  |
    #  |                  |   |   15          13 |
    #  |                  |   |    O           X |
    #  |                  |   |    O           X |
    #  |                  |   |    O           X |
    #  |                  |   | X  O  X        X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0   pips X 23 O 300
    # 6-2: 4/off with the 6 is not allowed while a checker stands on 6 (higher); 6/off 4/2 is.
    state = pos({6: 1, 4: 1, 1: 13}, {20: 15}, (6, 2))
    assert refusal(state, "4/off") == (
        "the dice are 6-2: 4/off needs a 4 (a larger die bears off only from the highest point)"
    )
    assert len(state.parse_move("6/off 4/2")) == 2


def test_a_play_that_wastes_a_die_is_refused_saying_both_must_be_used():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | O                |   |             O  X |
    #  | O                |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            11    |
    #  |                  |BAR|                  |
    #  |                  |   |               13 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |       O        X |
    #  |       X          |   |       O        X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0   pips X 47 O 88
    # 6-5: 24/19 leaves no 6 (19/13 and 10/4 are blocked), while 24/18 10/5 uses both dice.
    state = pos({24: 1, 10: 1, 1: 13}, {12: 2, 21: 2, 2: 11}, (6, 5))
    assert refusal(state, "24/19") == "you must use both dice when you can"


def test_when_one_die_plays_it_must_be_the_larger():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | O                |   |             O  X |
    #  | O                |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |             O    |
    #  |                  |   |            13    |
    #  |                  |BAR|                  |
    #  |                  |   |               14 |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  |                  |   |                X |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0
    #  bar X 0 O 0   off X 0 O 0   pips X 38 O 50
    # 6-5: after 24/18 or 24/19 the other die is blocked, so only the 6 may be played.
    state = pos({24: 1, 1: 14}, {12: 2, 2: 13}, (6, 5))
    assert refusal(state, "24/19") == "only one die can be played, and it must be the larger (6)"


def test_doubles_are_refused_past_the_four_dice_and_through_held_points():
    # 4-4 from the start (drawn above): 24/12 runs into O's 13-point (X's 12); 13/5(2) takes all
    # four 4s, so 8/4 has none left.
    state = G.from_position_id(START_POSITION_ID, dice=(4, 4))
    assert refusal(state, "24/12") == "24/12 is blocked (O holds 12)"
    assert refusal(state, "13/5(2) 8/4") == "the dice are 4-4: 8/4 needs another 4"
    assert len(state.parse_move("24/20")) == 1
