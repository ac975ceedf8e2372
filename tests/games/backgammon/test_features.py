"""Backgammon hand features (games/backgammon/features.py): the shot table, hand-drawn positions, the engine as oracle."""

from __future__ import annotations

import random

import numpy as np
import pytest

import games
from games.backgammon.features import (
    ESCAPES,
    EXTENDED_NAMES,
    EXTENDED_SIDE_NAMES,
    FEATURE_NAMES,
    NUM_EXTENDED,
    NUM_FEATURES,
    escapes,
    extended_features,
    hand_features,
    position_kind,
    shots,
)
from games.base import sample_outcome

BG = games.make("backgammon")
FEAT = games.make("backgammon", features="hand")


def side(points: dict[int, int]) -> np.ndarray:
    """One side's 26 counts [1, 26] (0 = off, 1-24, 25 = bar) from {point: checkers}; the rest borne off."""
    board = np.zeros((1, 26), dtype=np.uint8)
    for p, n in points.items():
        board[0, p] = n
    board[0, 0] = 15 - sum(points.values())
    return board


def features(state, player: int) -> dict[str, float]:
    return dict(zip(FEATURE_NAMES, FEAT.observations([state], player)[0, 204:].tolist(), strict=True))


# The classic table of shots (of 36) at a lone blot from a single checker d pips away, nothing in between.
SHOTS = {
    1: 11,
    2: 12,
    3: 14,
    4: 15,
    5: 15,
    6: 17,
    7: 6,
    8: 6,
    9: 5,
    10: 3,
    11: 2,
    12: 3,
    15: 1,
    16: 1,
    18: 1,
    20: 1,
    24: 1,
}


@pytest.mark.parametrize("distance", range(1, 25))
def test_shots_at_a_blot_follow_the_classic_table(distance):
    # my blot on my 24-point; the attacker on my point 24 - d (their 1 + d), or on their bar for d = 24
    me = side({24: 1})
    them = side({25: 1} if distance == 24 else {1 + distance: 1})
    assert round(float(shots(me, them)[0]) * 36) == SHOTS.get(distance, 0)


def test_made_points_block_combination_shots():
    #  attacker on my 12-point, my blot on my 18-point (6 away); I hold my 14, 15 and 16 points
    #  (2, 3 and 4 pips from the attacker): 2-2, 3-3 and 4-2 are blocked, 5-1 still hits through 17 or 13
    me = side({18: 1, 14: 2, 15: 2, 16: 2})
    them = side({13: 1})  # their 13-point is my 12-point
    assert round(float(shots(me, them)[0]) * 36) == 11 + 2


def test_a_checker_on_the_bar_shoots_only_by_entering():
    # their checker on the bar enters on my points 1-6: my blot on my 4-point is hit by 4s and
    # 3-1, 2-2, 1-1 (15 rolls); their checker on my 3-point could hit with 1s, but must enter first
    me = side({4: 1})
    assert round(float(shots(me, side({25: 1, 22: 1}))[0]) * 36) == 15
    assert round(float(shots(me, side({22: 1}))[0]) * 36) == 11


def test_the_start_position_by_hand():
    # X's 24-point anchor, 13-, 8-, 6-points; 167 pips; O's 6-point is X's 19-point, in front of X's back checkers
    state = BG.initial_state()
    f = features(state, 0)
    assert f["own_pips"] == pytest.approx(1.0) and f["opp_pips"] == pytest.approx(1.0)
    assert f["own_back"] == pytest.approx(2 / 15) and f["own_home"] == pytest.approx(5 / 15)
    assert f["own_board"] == pytest.approx(1 / 6) and f["own_prime"] == pytest.approx(1 / 6)
    assert f["own_anchors"] == pytest.approx(1 / 2) and f["own_blots"] == 0.0 and f["own_shots"] == 0.0
    assert f["own_blockade"] == pytest.approx(1 / 6)
    assert f["contact"] == 1.0
    assert [f[k.replace("own_", "opp_")] for k in FEATURE_NAMES[:9]] == [f[k] for k in FEATURE_NAMES[:9]]


def test_a_prime_a_blot_and_a_race():
    #  X: 3-, 4-, 5-, 6-, 7-points made (a 5-prime), a blot on the 9    O: two checkers back on X's 2-point (O's 23)
    state = BG.from_points({3: 2, 4: 2, 5: 2, 6: 2, 7: 2, 9: 1}, {23: 2})
    f = features(state, 0)
    assert f["own_prime"] == pytest.approx(5 / 6) and f["own_board"] == pytest.approx(4 / 6)
    assert f["own_blots"] == pytest.approx(1 / 5)
    # O's checkers on X's 2-point hit the blot 7 away only with 6-1 played 6 first (via X's 8): 5-2 and
    # 4-3 land on X's made points whichever die goes first
    assert f["own_shots"] == pytest.approx(2 / 36)
    # O's rearmost checkers (its 23-point, in X's home) face X's 3-8 points: five of those six are made
    assert f["opp_blockade"] == pytest.approx(5 / 6) and f["opp_back"] == pytest.approx(2 / 15)
    assert f["contact"] == 1.0
    race = BG.from_points({3: 2, 4: 2, 9: 1}, {10: 2, 6: 3})  # O's 10-point is X's 15: everyone is past
    assert features(race, 0)["contact"] == 0.0 and features(race, 1)["contact"] == 0.0


def test_observation_appends_the_features_after_tesauros_units():
    assert FEAT.observation_shape == (204 + NUM_FEATURES,) and BG.observation_shape == (204,)
    rng = random.Random(2)
    state = FEAT.initial_state()
    for _ in range(40):
        action = sample_outcome(state, rng) if state.is_chance() else rng.choice(state.legal_actions())
        state = state.apply(action)
        if state.is_terminal():
            break
        for player in (0, 1):
            one = state.observation(player)
            assert one.shape == (223,) and np.array_equal(one, FEAT.observations([state], player)[0])
            assert np.array_equal(one[:204], BG.observations([state], player)[0])
    assert hand_features(np.zeros((0, 2, 26), dtype=np.uint8)).shape == (0, NUM_FEATURES)


def test_shots_agree_with_the_engines_hitting_plays():
    # the engine is the oracle: on how many of 36 rolls does the player to roll have a legal play that
    # hits? The feature ignores the rule that both dice must be played (a rare difference)
    rng, agree, total = random.Random(1), 0, 0
    for _ in range(12):
        state = BG.initial_state()
        while not state.is_terminal():
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
                continue
            state = rng.choice(state.distinct_turns()).afterstate
            if state.is_terminal():
                break
            attacker, victim = state.turn, 1 - state.turn
            if state.boards[attacker][25]:
                continue
            engine = 0
            for outcome, p in state.chance_outcomes():
                rolled = state.apply(outcome)
                if any(t.afterstate.boards[victim][25] > state.boards[victim][25] for t in rolled.distinct_turns()):
                    engine += round(p * 36)
            me, them = (np.array([state.boards[s]], dtype=np.uint8) for s in (victim, attacker))
            agree += round(float(shots(me, them)[0]) * 36) == engine
            total += 1
    assert total > 500 and agree / total >= 0.99


# --- features=extended: the escape table, the start position worked by hand, constructed positions

EXT = games.make("backgammon", features="extended")


def extended(own: dict[int, int], opp: dict[int, int]) -> dict[str, float]:
    """The 41 extended units of one position (own side's points in its frame, the opponent's in its own)."""
    boards = np.stack([side(own), side(opp)], axis=1)  # [1, 2, 26]
    return dict(zip(EXTENDED_NAMES, extended_features(boards)[0].tolist(), strict=True))


def test_escape_table_counts_the_rolls_that_get_past_blocked_points():
    assert ESCAPES[0] == 36  # nothing ahead
    assert ESCAPES[0b111111] == 0  # a six-prime right in front: no roll gets out
    # one point 5 pips ahead: 4-1 and 3-2 land on it, 5-5 cannot take its first step -> 36 - 4 - 1
    assert ESCAPES[1 << 4] == 31
    # points 1 and 2 ahead: sums 1 and 2 (1-1), 2-1 (both dice blocked) and 2-2 (first step blocked) -> 36 - 1 - 2 - 1
    assert ESCAPES[0b11] == 32


def test_extended_units_of_the_start_position_worked_by_hand():
    start = {24: 2, 13: 5, 8: 3, 6: 5}
    f = extended(start, start)
    # my back checkers (my 24 = their 1) face their 6, 8 and 13 points 5, 7 and 12 pips ahead:
    # sums 5 (4 rolls), 7 (6), 12 (1) and 5-5 blocked -> 24 escapes
    assert f["own_escapes"] == pytest.approx(24 / 36)
    # the fewest escapes from my 16-24 points: my 23 (their 2) with their points 4, 6 and 11 ahead: 22
    assert f["own_contained"] == pytest.approx(14 / 36) and f["own_contained2"] == pytest.approx((14 / 36) ** 2)
    assert f["own_acontained"] == pytest.approx(14 / 36)  # my rearmost is on 24: the same points
    # (24-6)*2*24 + (13-6)*5*34 + (8-6)*3*30 = 864 + 1190 + 180 = 2234 (escapes from my 13 and 8 points: 34, 30)
    assert f["own_mobility"] == pytest.approx(2234 / 3600)
    assert f["own_break"] == pytest.approx(1.0)  # 23*2 + 12*5 + 7*3 + 5*5 = 152 pips past their rearmost (my 1)
    assert f["own_back_anchor"] == pytest.approx(23 / 24) and f["own_fwd_anchor"] == pytest.approx(1 / 6)
    # mean 0-based point floor(152 / 15) = 10; behind it 2 on 23 and 5 on 12: (2*169 + 5*4) // 7 = 51
    assert f["own_moment2"] == pytest.approx(51 / 400)
    assert f["own_enter"] == 0.0
    assert all(f[f"opp_{n}"] == f[f"own_{n}"] for n in EXTENDED_SIDE_NAMES)  # the start is symmetric


def test_a_checker_behind_a_full_prime_has_no_escapes_and_the_bar_counts_closed_points():
    # Their prime on their 7-12 (my 18-13): my checker on my 19 (their 6) is right behind it.
    #   my 24 . . . . . 19 | 18 17 16 15 14 13 | ...        X = mine, O = theirs
    #        .           X |  O  O  O  O  O  O |
    f = extended({19: 1, 6: 14}, {12: 2, 11: 2, 10: 2, 9: 2, 8: 2, 7: 2, 1: 3})
    assert f["own_escapes"] == 0.0 and f["own_contained"] == 1.0 and f["own_acontained"] == 1.0
    assert f["own_back_anchor"] == pytest.approx(5 / 24) and f["own_fwd_anchor"] == 0.0
    # two of mine on the bar against three closed points of their home board: 2 * 3 / 12
    g = extended({25: 2, 6: 13}, {1: 2, 2: 2, 3: 2, 13: 9})
    assert g["own_enter"] == pytest.approx(0.5)
    # a pure race: nothing to move past their rearmost, no containment from behind
    r = extended({6: 5, 5: 10}, {6: 5, 5: 10})
    assert r["own_break"] == 0.0 and r["own_acontained"] == 0.0 and r["contact"] == 0.0


def test_extended_observation_begins_with_the_hand_one_and_one_state_matches_the_batch():
    rng = random.Random(4)
    states, state = [], EXT.initial_state()
    while not state.is_terminal():
        state = state.apply(sample_outcome(state, rng) if state.is_chance()
                            else rng.choice(state.legal_actions()))  # fmt: skip
        states.append(state)
    assert EXT.observation_shape == (204 + NUM_EXTENDED,) and NUM_EXTENDED == 41
    batch = EXT.observations(states, 1)
    assert np.array_equal(batch[:, : 204 + NUM_FEATURES], FEAT.observations(states, 1))
    assert np.allclose(np.stack([s.observation(1) for s in states]), batch)
    assert escapes(np.zeros((0, 26), np.uint8), np.zeros((0, 26), np.uint8)).shape == (0, 25)


def test_position_kinds_of_a_backgame_a_holding_game_a_race_and_the_start():
    #  +13-14-15-16-17-18------19-20-21-22-23-24-+   O: player 1
    #  | X        O  O    |   | O  O  O  X  O  X |
    #  | X        O  O    |   | O  O  O  X  O  X |
    #  | X        O  O    |   | O                |
    #  |                  |BAR|                  |
    #  |             X    |   | X                |
    #  |             X    |   | X                |
    #  |             X    |   | X                |
    #  |             X    |   | X                |
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+   X: player 0, 96 pips behind, holds O's 1- and 3-points
    o = {6: 3, 5: 2, 4: 2, 2: 2, 8: 3, 9: 3}
    backgame = BG.from_points({24: 2, 22: 2, 13: 3, 8: 4, 6: 4}, o)
    assert position_kind(backgame.boards) == "backgame"
    assert position_kind((backgame.boards[1], backgame.boards[0])) == "backgame"  # whoever is on roll
    assert position_kind(BG.from_points({24: 2, 13: 5, 8: 4, 6: 4}, o).boards) == "contact"  # one anchor: holding
    assert position_kind(BG.from_points({24: 1, 22: 1, 13: 5, 8: 4, 6: 4}, o).boards) == "contact"  # blots, no points
    assert position_kind(BG.from_points({3: 2, 4: 2, 9: 1}, {10: 2, 6: 3}).boards) == "race"
    assert position_kind(BG.initial_state().boards) == "contact"
