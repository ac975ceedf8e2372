"""Batched afterstates (games/backgammon/plays.py) against the scalar `plays()` the gnubg oracle checks."""

from __future__ import annotations

import numpy as np
import pytest

import games
from games.backgammon import START_POSITION_ID
from games.base import TERMINAL, Afterstates, NoDecisionError
from games.testing import random_playout

G = games.make("backgammon")
# gnubg's distinct-play counts from the standard start, per roll (as tests/games/backgammon/test_rules.py pins them)
START_COUNTS = {
    "11": 42, "12": 15, "13": 16, "14": 14, "15": 8, "16": 10, "22": 75, "23": 17, "24": 18, "25": 8, "26": 14,
    "33": 73, "34": 17, "35": 9, "36": 14, "44": 52, "45": 9, "46": 14, "55": 4, "56": 7, "66": 11,
}  # fmt: skip


def _same_as_plays(nodes, batch):
    """Row j of the batch is the j-th afterstate of `plays()` over the nodes in turn, the same State."""
    expected = [(i, t.afterstate) for i, n in enumerate(nodes) for t in n.plays()]
    assert len(batch) == len(expected)
    assert batch.node.tolist() == [i for i, _ in expected]
    for j, (_, want) in enumerate(expected):
        got = batch.state(j)
        assert (got.boards, got.current_player, got.turn, got.dice) == (want.boards, want.current_player, want.turn, ())


def test_every_opening_roll_in_one_batch_has_gnubgs_counts_in_plays_order():
    nodes = [G.from_position_id(START_POSITION_ID, dice=(int(r[0]), int(r[1]))) for r in START_COUNTS]
    batch = G.afterstate_batch(nodes)
    counts = np.bincount(batch.node, minlength=len(nodes))
    assert dict(zip(START_COUNTS, counts.tolist(), strict=True)) == START_COUNTS
    _same_as_plays(nodes, batch)


def test_random_games_every_decision_node_mid_turn_too_in_one_batch():
    nodes = []
    for seed in range(3):
        states, _ = random_playout(G, seed=seed)
        nodes.extend(s for s in states if s.current_player in (0, 1))
    assert any(n.left < len(n.dice) for n in nodes) and any(len(n.dice) == 4 for n in nodes)
    batch = G.afterstate_batch(nodes)
    _same_as_plays(nodes, batch)
    assert batch.position_class().tolist() == [G.position_class(batch.state(j)) for j in range(len(batch))]


def test_forced_and_partial_plays_and_a_hit_from_the_bar():
    larger_die = G.from_points({24: 1, 10: 1, 1: 13}, {19: 2, 13: 2, 3: 2, 2: 9}, dice=(6, 5))
    doubles_part = G.from_points({24: 1, 1: 14}, {16: 2, 2: 13}, dice=(5, 5))  # 24/14, then 14/9 is blocked
    enter_and_hit = G.from_points({25: 1, 13: 14}, {4: 1, 6: 14}, dice=(4, 4))  # bar/21* (O's 4-point) and on
    nodes = [larger_die, doubles_part, enter_and_hit]
    batch = G.afterstate_batch(nodes)
    _same_as_plays(nodes, batch)
    plays = {nodes[1].format_play(t.actions) for t in nodes[1].plays()}
    assert plays == {"24/14"} and np.count_nonzero(batch.node == 1) == 1
    hits = [batch.state(j) for j in np.flatnonzero(batch.node == 2)]
    assert all(s.boards[1][25] == 1 for s in hits)  # O's blot on X's 21-point is on the bar in every play


@pytest.mark.parametrize("features", ["none", "hand", "extended"])
def test_observations_of_the_boards_equal_the_states_observations(features):
    encoder = games.make("backgammon", features=features)
    states, _ = random_playout(G, seed=4)
    nodes = [s for s in states if s.current_player in (0, 1)]
    batch = G.afterstate_batch(nodes)
    rows = [batch.state(j) for j in range(len(batch))]
    for player in (0, 1):
        assert np.array_equal(batch.observations(encoder, player), encoder.observations(rows, player))


def test_a_finished_game_and_a_database_position_are_flagged():
    #  X bears off its last two checkers with 2-1; O has four checkers home, one borne off
    last = G.from_points({2: 1, 1: 1}, {1: 4}, dice=(2, 1))
    both_home = G.from_points({6: 2, 5: 2}, {1: 4}, dice=(6, 5))
    batch = G.afterstate_batch([last, both_home])
    over = [j for j in range(len(batch)) if batch.state(j).is_terminal()]
    assert np.flatnonzero(batch.maybe_over).tolist() == over == [0]
    assert batch.maybe_exact.tolist() == [G.exact_value(batch.state(j), 0) is not None for j in range(len(batch))]
    assert batch.maybe_exact[1:].all()


def test_cube_states_and_other_games_take_the_generic_batch():
    cube = games.make("backgammon", cube="money")
    states, _ = random_playout(cube, seed=1)
    nodes = [s for s in states if s.current_player in (0, 1) and not getattr(s, "cube_decision", None)][:40]
    batch = cube.afterstate_batch(nodes)
    assert type(batch) is Afterstates
    _same_as_plays(nodes, batch)
    ttt = games.make("tictactoe")
    start = ttt.initial_state()
    batch = ttt.afterstate_batch([start, start.apply(4)])
    assert batch.node.tolist() == [0] * 9 + [1] * 8
    assert [batch.state(j).key() for j in range(9)] == [t.afterstate.key() for t in start.distinct_turns()]


def test_roll_batch_gives_each_chance_nodes_21_rolls_and_their_plays_in_order():
    chance = []
    for seed in range(2):
        states, _ = random_playout(G, seed=seed)
        chance.extend(s for s in states if s.is_chance() and s.turn >= 0)
    rolled = G.roll_batch(chance)
    decisions = [(i, p, c.apply(o)) for i, c in enumerate(chance) for o, p in c.chance_outcomes()]
    assert rolled.owner.tolist() == [i for i, _, _ in decisions]
    assert rolled.prob.tolist() == [p for _, p, _ in decisions]
    assert rolled.player.tolist() == [d.current_player for _, _, d in decisions]
    _same_as_plays([d for _, _, d in decisions], rolled.afterstates)
    single = np.bincount(rolled.afterstates.node) == 1
    assert single.any()  # some rolls have one play only (forced, or PASS from the bar)
    assert G.roll_batch([G.initial_state()]).owner.tolist() == [0] * 30  # the opening roll: the generic batch


def test_the_generic_roll_batch_refuses_an_outcome_that_is_no_decision():
    class Ends:  # a chance node whose only outcome ends the game
        def chance_outcomes(self):
            return [("end", 1.0)]

        def apply(self, outcome):
            return type("Over", (), {"current_player": TERMINAL})()

    with pytest.raises(NoDecisionError, match="leads to no decision"):
        games.make("tictactoe").roll_batch([Ends()])
