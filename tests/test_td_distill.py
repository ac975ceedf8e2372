"""Lookahead targets (training/td/distill.py): 1-ply values per output, their perspectives, and the fit."""

from __future__ import annotations

import random

import numpy as np
import pytest

import games
from training.td import BUILTIN, load_checkpoint
from training.td.distill import distill, fit, lookahead_targets, sample_positions
from training.td.lookahead import forward, lookahead_equity, outputs

HAND = games.make("backgammon", features="hand")


def test_a_certain_gammon_loss_one_roll_ahead_is_the_movers_target_on_every_output():
    #  O (to roll, player 1): one checker on its 1-point, 14 off — every roll bears it off.
    #  X (player 0, just moved): 15 checkers on its 6-point, none off — a gammon, not a backgammon.
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    after = HAND.from_points({1: 1}, {6: 15}, player=1)
    targets = lookahead_targets(net, head, [(after, 0)], exact=True)
    #              win  gammon  bg   loss  lose g  lose bg   (X's view)
    assert targets[0].tolist() == pytest.approx([0.0, 0.0, 0.0, 1.0, 1.0, 0.0])
    mirrored = HAND.from_points({1: 1}, {6: 15}, player=0)  # the same with the colours swapped: O has just moved
    assert lookahead_targets(net, head, [(mirrored, 1)], exact=True)[0].tolist() == pytest.approx(targets[0].tolist())


def test_lookahead_targets_give_the_1_ply_equity_of_the_search_on_self_play_positions():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    positions = sample_positions(HAND, net, head, 24, random.Random(3), exact=True)
    assert len(positions) == 24 and {m for _, m in positions} == {0, 1}
    assert not any(a.is_terminal() or HAND.exact_value(a, m) is not None for a, m in positions)
    targets = lookahead_targets(net, head, positions, exact=True)
    net.exact = True
    want = [lookahead_equity(net, head, a, m) for a, m in positions]  # the 1-ply player's own recursion
    assert head.equity(targets) == pytest.approx(want, abs=1e-5)
    assert targets.min() >= -1e-6 and targets.max() <= 1 + 1e-6


def test_fit_moves_the_outputs_towards_the_targets_and_distill_is_reproducible():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    positions = sample_positions(HAND, net, head, 40, random.Random(4), exact=True)
    targets = lookahead_targets(net, head, positions, exact=True)

    def error() -> float:
        rows = [outputs(forward(net, [a], m))[0] for a, m in positions]
        return float(np.mean((np.array(rows) - targets) ** 2))

    before = error()
    fit(net, positions, targets, alpha=0.05, epochs=20, rng=random.Random(0))
    assert error() < 0.75 * before
    a, b = (load_checkpoint(BUILTIN, HAND)[:2] for _ in range(2))
    for net_, head_ in (a, b):
        distill(HAND, net_, head_, positions=16, rounds=2, epochs=1, alpha=0.01, seed=7, exact=True)
    assert np.array_equal(a[0].flat, b[0].flat) and not np.array_equal(
        a[0].flat, load_checkpoint(BUILTIN, HAND)[0].flat
    )
