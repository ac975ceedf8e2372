"""Lookahead targets (training/td/distill.py): 1-ply values per output, their perspectives, and the fit."""

from __future__ import annotations

import random

import numpy as np
import pytest

import games
from games.backgammon import START_POSITION_ID
from games.base import sample_outcome
from training.td import BUILTIN, load_checkpoint
from training.td.distill import (
    centred_targets,
    choice_agreement,
    distill,
    encode_positions,
    fit,
    fit_path,
    fit_targets,
    load_targets,
    lookahead_targets,
    make_targets,
    network_game,
    node_targets,
    parse_fits,
    sample_positions,
    sample_turns,
    save_targets,
)
from training.td.lookahead import (
    afterstates,
    evaluate_afterstates,
    evaluate_states,
    forward,
    lookahead_equity,
    outputs,
)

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


def test_targets_from_the_roll_batch_equal_the_node_by_node_ones_to_the_bit():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    positions = sample_positions(HAND, net, head, 60, random.Random(5), exact=True, candidates=3, within=0.1)
    batched = lookahead_targets(net, head, positions, exact=True)  # both movers in each batch of 16
    node_by_node = np.zeros_like(batched)
    net.exact = True  # as lookahead_targets sets it
    for lo in range(0, len(positions), 16):
        node_targets(net, head, positions, list(range(lo, min(lo + 16, len(positions)))), True, node_by_node)
    assert np.array_equal(batched, node_by_node)


@pytest.mark.parametrize("optimizer, alpha", [("sgd", 0.05), ("adam", 0.003)])
def test_fit_moves_the_outputs_towards_the_targets_and_distill_is_reproducible(optimizer: str, alpha: float):
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    positions = sample_positions(HAND, net, head, 40, random.Random(4), exact=True)
    targets = lookahead_targets(net, head, positions, exact=True)

    def error() -> float:
        rows = [outputs(forward(net, [a], m))[0] for a, m in positions]
        return float(np.mean((np.array(rows) - targets) ** 2))

    before = error()
    fit(
        net,
        encode_positions(net, positions),
        targets,
        alpha=alpha,
        epochs=20,
        rng=random.Random(0),
        optimizer=optimizer,
    )
    assert error() < 0.75 * before
    a, b = (load_checkpoint(BUILTIN, HAND)[:2] for _ in range(2))
    for net_, head_ in (a, b):
        distill(
            HAND,
            net_,
            head_,
            16,
            rounds=2,
            epochs=1,
            alpha=alpha / 5,
            seed=7,
            exact=True,
            candidates=2,
            within=0.1,
            centred=True,
            optimizer=optimizer,
        )
    assert np.array_equal(a[0].flat, b[0].flat) and not np.array_equal(
        a[0].flat, load_checkpoint(BUILTIN, HAND)[0].flat
    )


def test_candidates_are_the_opening_turns_best_afterstates_at_0_ply_the_chosen_first():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    rng = random.Random(9)
    state = HAND.initial_state()
    while state.is_chance():  # the opening roll, drawn as sample_positions draws it
        state = state.apply(sample_outcome(state, rng))
    ts = afterstates(state)
    eq, _ = evaluate_afterstates(net, head, ts, state.current_player)
    best = sorted(range(len(ts)), key=lambda i: -eq[i])[:3]
    got = sample_positions(HAND, net, head, 3, random.Random(9), exact=True, candidates=3, within=1.0)
    assert [a.position_id() for a, _ in got] == [ts[i].afterstate.position_id() for i in best]
    assert {m for _, m in got} == {state.current_player}


def test_candidates_within_zero_equity_keep_only_the_chosen_afterstates():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    alone = sample_positions(HAND, net, head, 30, random.Random(2), exact=True)
    within_zero = sample_positions(HAND, net, head, 30, random.Random(2), exact=True, candidates=4, within=0.0)
    assert [(a.position_id(), m) for a, m in within_zero] == [(a.position_id(), m) for a, m in alone]


def test_centred_targets_keep_each_turns_differences_at_the_networks_own_mean():
    current = np.array([[0.5, 0.1], [0.3, 0.1], [0.9, 0.0], [0.2, 0.4]])
    targets = np.array([[0.6, 0.3], [0.2, 0.1], [0.7, 0.2], [0.1, 0.0]])
    turn = np.array([0, 0, 1, 2])
    # turn 0: the network's means (0.4, 0.1), the targets' (0.4, 0.2) -> shift (0, -0.1); a lone row takes the network's value
    np.testing.assert_allclose(
        centred_targets(current, targets, turn), [[0.6, 0.2], [0.2, 0.0], [0.9, 0.0], [0.2, 0.4]], atol=1e-6
    )


def test_choice_agreement_counts_the_turns_whose_best_row_is_the_targets_best():
    game = games.make("backgammon", features="extended")
    net, head = load_checkpoint(BUILTIN, game)[:2]
    start = game.from_position_id(START_POSITION_ID, dice=(3, 1))
    rows = [t.afterstate for t in afterstates(start)][:6]
    x = game.observations(rows, 0)
    own = net.forward_np(x)[-1]  # [6, n]: the network's own outputs as targets agree everywhere
    eq = head.equity(own)
    assert len(set(eq.round(6).tolist())) == 6  # no ties among the six
    turn = np.array([0, 0, 1, 1, 1, 2])  # turn 2 has a single row: not counted
    assert choice_agreement(net, head, x, own, turn) == 1.0
    swapped = own.copy()
    best0 = int(np.argmax(eq[:2]))
    swapped[[0, 1]] = own[[1, 0]]  # turn 0's targets prefer the other row; turn 1 untouched
    assert best0 in (0, 1) and choice_agreement(net, head, x, swapped, turn) == 0.5


def test_sample_turns_group_a_turns_candidates_and_count_n_positions_in_all():
    net, head = load_checkpoint(BUILTIN, HAND)[:2]
    turns = sample_turns(HAND, net, head, 50, random.Random(5), exact=True, candidates=3, within=0.2)
    assert sum(len(t) for t in turns) == 50 and max(len(t) for t in turns) == 3
    for t in turns:
        assert len({m for _, m in t}) == 1 and len({a.position_id() for a, _ in t}) == len(t)
        eq = [float(evaluate_states(net, head, [a], m)[0][0]) for a, m in t]
        assert all(eq[0] - 0.2 - 1e-6 <= e <= eq[0] + 1e-6 for e in eq)  # the chosen first, the rest within 0.2
    flat = sample_positions(HAND, net, head, 50, random.Random(5), exact=True, candidates=3, within=0.2)
    assert [(a.position_id(), m) for a, m in flat] == [(a.position_id(), m) for t in turns for a, m in t]


def test_saved_targets_join_with_each_files_turns_after_the_last_and_a_fit_keeps_the_networks_counts(tmp_path):
    game = network_game(BUILTIN)  # the shipped network's own game (its input features)
    assert game.options == games.make("backgammon", features="extended").options
    net, head, _, payload = load_checkpoint(BUILTIN, game)
    a, b = (make_targets(game, net, head, 8, seed, exact=True, candidates=2, within=0.1) for seed in (1, 2))
    files = [save_targets(tmp_path / f"t{i}.npz", t) for i, t in enumerate((a, b))]
    joined = load_targets(files, net.sizes[0], head.n)
    assert np.array_equal(joined.x, np.concatenate([a.x, b.x])) and len(joined.x) == 16
    assert np.array_equal(joined.targets, np.concatenate([a.targets, b.targets]))
    assert joined.turn.tolist() == [*a.turn.tolist(), *(b.turn + a.turn.max() + 1).tolist()]
    assert parse_fits("0.01:2,0.1:1") == [(0.01, 2), (0.1, 1)] and parse_fits("0.01") is None
    (out,) = fit_targets(BUILTIN, game, joined, [(0.001, 1)], tmp_path / "d.pt", holdout=0.25, log=lambda _: None)
    assert out == fit_path(tmp_path / "d.pt", 0.001, 1) == tmp_path / "d-a0.001-e1.pt"
    fitted, _, _, written = load_checkpoint(out, game)
    assert written["step"] == payload["step"] and written["extra"]["play_defaults"] == payload["extra"]["play_defaults"]
    assert not np.array_equal(fitted.flat, net.flat)
    (tmp_path / "bad.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="bad.npz: not a file of saved targets"):
        load_targets([tmp_path / "bad.npz"], net.sizes[0], head.n)
    with pytest.raises(ValueError, match="the network has 3 / "):
        load_targets(files, 3, head.n)
