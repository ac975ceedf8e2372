"""Cubeful rollouts (mcts/cubeful_rollout.py): last-roll cube decisions by hand, forced choices, VR, refusals."""

from __future__ import annotations

import numpy as np
import pytest

import games
from games.agent import Agent, cube_action_named, is_cube_decision
from games.base import Afterstates, State
from mcts.cubeful_rollout import cubeful_rollout, proper_cube_action
from mcts.rollout import RolloutError
from training.td.agent import load_agent

CUBE = games.make("backgammon", cube="money")  # Jacoby and beavers on (gnubg's money defaults)


class ExactCubeAgent(Agent):
    """Exact bear-off values (cubeless, per unit of the cube) and a last-roll cube rule: with e the roller's exact
    cubeless equity, double iff e > 0 and take iff e > -1/2 (the dead cube: double/take is worth 2e)."""

    def act(self, state: State) -> int:
        """Cube decisions only: the rollout plays the checkers from the batch (`plays_afterstate_values`)."""
        assert is_cube_decision(state)
        if state.cube.decision == "double":
            e = state.game.exact_value(state, state.current_player)
            return cube_action_named(state, "double" if e > 0 else "roll")
        e = state.game.exact_value(state.apply(cube_action_named(state, "take")), state.current_player)
        return cube_action_named(state, "take" if e > -0.5 else "drop")

    def afterstate_values(self, batch: Afterstates, players: np.ndarray) -> np.ndarray:
        """[M, 7]: the exact equity per unit of the cube and its win/loss probabilities (no gammons left)."""
        out = np.zeros((len(batch), 7))
        for j in range(len(batch)):
            s, p = batch.state(j), int(players[j])
            v = s.returns()[p] / s.cube.value if s.is_terminal() else s.game.exact_value(s, p)
            assert v is not None, "a position outside the bear-off database"
            out[j, 0], out[j, 1], out[j, 4] = v, (1 + v) / 2, (1 - v) / 2
        return out

    def plays_afterstate_values(self) -> bool:
        """Its plays maximise the exact values."""
        return True


# X (player 0) to roll, O one checker on its 1 point (O bears off at its next roll): X wins iff it bears off now, so
# with the cube centred no double is worth e = 2p - 1 and double/take 2e (a dead cube): p from the checkers.
LAST_ROLL = {  # X's checkers: (P(X bears off this roll) in 36ths, the proper cube action)
    (5,): (31, "double, pass"),  # e = 26/36, double/take 52/36 > 1: O passes
    (2, 3): (25, "double, take"),  # e = 14/36, double/take 28/36 < 1
    (3, 4): (17, "no double, beaver"),  # e = -2/36: double/take -4/36 (a beaver for O)
}


def last_roll(points: tuple[int, ...], **cube: object) -> State:
    return CUBE.from_points({p: points.count(p) for p in points}, {1: 1}, **cube)


@pytest.mark.parametrize("points", sorted(LAST_ROLL))
def test_last_roll_cube_decisions_by_hand(points):
    wins, action = LAST_ROLL[points]
    e = (2 * wins - 36) / 36
    for vr in (False, True):  # quasi-random first rolls: every 36 trials each roll once, so both are exact
        r = cubeful_rollout(ExactCubeAgent(), last_roll(points), trials=36, seed=1, variance_reduction=vr)
        assert r.no_double.equity == pytest.approx(e) and r.double_take.equity == pytest.approx(2 * e)
        assert r.double_pass == 1.0 and r.cube == 1 and r.beaver and r.action() == action
        assert r.played.player == 0
    # the variance-reduced trials each exact (a perfect evaluator: the luck is all the noise)
    assert np.allclose(r.no_double.values[:, 0], e) and np.allclose(r.double_take.values[:, 0], 2 * e)


def test_as_played_double_pass_is_one_and_the_take_and_no_double_are_its_own_choices():
    passed = cubeful_rollout(ExactCubeAgent(), last_roll((5,)), trials=12, seed=0)
    assert passed.played_as == "double, pass" and np.all(passed.played.values[:, 0] == 1.0)
    taken = cubeful_rollout(ExactCubeAgent(), last_roll((2, 3)), trials=36, seed=0)
    assert taken.played_as == "double, take" and taken.played is taken.double_take
    held = cubeful_rollout(ExactCubeAgent(), last_roll((3, 4)), trials=36, seed=0)
    assert held.played_as == "no double" and held.played is held.no_double


def test_the_unit_is_the_cube_at_the_start_and_each_side_and_owner():
    e = 14 / 36  # X {2, 3}: X wins 25 of 36
    owned = cubeful_rollout(ExactCubeAgent(), last_roll((2, 3), cube_value=2, cube_owner=0), trials=36, seed=0)
    assert owned.cube == 2  # a redouble to 4, normalised by 2: the same per-unit values
    assert owned.no_double.equity == pytest.approx(e) and owned.double_take.equity == pytest.approx(2 * e)
    theirs = cubeful_rollout(ExactCubeAgent(), last_roll((2, 3), cube_value=2, cube_owner=1), trials=36, seed=0)
    assert theirs.no_double is None and theirs.action() is None and theirs.played_as == ""  # X may not double
    assert theirs.played.equity == pytest.approx(e)
    offered = cubeful_rollout(ExactCubeAgent(), last_roll((2, 3), double_offered=True), trials=36, seed=0)
    assert offered.played.player == 1 and offered.played_as == "take"  # O's take, from O's side, per the cube of 1
    assert offered.played.equity == pytest.approx(-2 * e)


def test_proper_cube_action_words():
    assert proper_cube_action(0.5, 0.8) == "double, take"
    assert proper_cube_action(0.7, 1.3) == "double, pass"
    assert proper_cube_action(0.3, 0.2) == "no double, take"
    assert proper_cube_action(1.2, 2.0) == "too good to double, pass"
    assert proper_cube_action(-0.1, -0.3, beaver=True) == "no double, beaver"
    assert proper_cube_action(-0.1, -0.3) == "no double, take"


def test_same_seed_same_result_and_refusals():
    start = CUBE.from_points({2: 1, 4: 1, 5: 1}, {1: 1, 3: 1, 4: 1})
    a = cubeful_rollout(ExactCubeAgent(), start, trials=24, seed=4, variance_reduction=False)
    b = cubeful_rollout(ExactCubeAgent(), start, trials=24, seed=4, variance_reduction=False)
    c = cubeful_rollout(ExactCubeAgent(), start, trials=24, seed=5, variance_reduction=False)
    assert np.array_equal(a.no_double.values, b.no_double.values)
    assert np.array_equal(a.double_take.values, b.double_take.values)
    assert not np.array_equal(a.no_double.values, c.no_double.values)
    with pytest.raises(RolloutError, match="doubling cube"):
        cubeful_rollout(ExactCubeAgent(), games.make("backgammon").from_points({6: 1}, {1: 1}), trials=2)
    with pytest.raises(RolloutError, match="money play"):
        cubeful_rollout(ExactCubeAgent(), games.make("backgammon", match=5).initial_state(), trials=2)
    with pytest.raises(RolloutError, match="truncation"):
        cubeful_rollout(ExactCubeAgent(), start, trials=2, truncate=4)
    with pytest.raises(RolloutError, match="trials"):
        cubeful_rollout(ExactCubeAgent(), start, trials=0)


# A short contact position: each side has a checker back behind the other's home board; O owns the cube at 2, so
# only O's redoubles are decided (one set of trials).
CONTACT = CUBE.from_points({20: 1, 5: 2, 2: 1}, {22: 1, 6: 2, 4: 1}, cube_value=2, cube_owner=1)


def test_variance_reduction_with_the_cube_lowers_the_error_and_stays_unbiased():
    td = load_agent("builtin", CUBE, seed=0, ply=0)
    plain = cubeful_rollout(td, CONTACT, trials=36, seed=7, variance_reduction=False).played
    reduced = cubeful_rollout(td, CONTACT, trials=36, seed=7).played
    assert plain.equity_se >= 1.5 * reduced.equity_se, (plain.equity_se, reduced.equity_se)
    assert abs(plain.equity - reduced.equity) < 3 * (plain.equity_se**2 + reduced.equity_se**2) ** 0.5
    # the same games: each reduced trial is its plain result less the luck it gave back (the cube-scaled terms)
    assert np.allclose(plain.values[:, 0], reduced.values[:, 0] + reduced.luck[:, 0])
    points = 2 * plain.values[:, 0]  # the points each game paid X (the cube at 2 or more): even numbers
    assert np.allclose(points, 2 * np.round(points / 2)) and (np.abs(points) >= 2).all()
