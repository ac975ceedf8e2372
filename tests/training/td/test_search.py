"""TD search (training/td/search.py): the move filter, 2-ply equities against a slow recursion, agent options."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import games
from selfplay.agents import make_agent
from training.td import BUILTIN, load_checkpoint
from training.td.lookahead import afterstates, evaluate_states, game_over_payoff, lookahead_equity
from training.td.search import MoveFilter, search_equities, survivors, two_ply

BG = games.make("backgammon")
TD_TINY = Path(__file__).resolve().parents[2] / "data" / "td-hand-tiny.pt"  # a checkpoint without play defaults


def test_survivors_keep_at_most_top_within_the_margin_best_first():
    eq = np.array([0.10, 0.30, -np.inf, 0.25, 0.14, 0.29])
    assert survivors(eq, top=0, within=np.inf).tolist() == [1, 5, 3, 4, 0]
    assert survivors(eq, top=0, within=0.06).tolist() == [1, 5, 3]  # 0.30 - 0.06 = 0.24
    assert survivors(eq, top=2, within=0.16).tolist() == [1, 5]
    assert survivors(np.full(3, -np.inf), top=2, within=1.0).tolist() == []


def _zero_ply(net, head, state, player):
    """Equity for `player` of a state `player` has just made (exact when the game is over), the slow way."""
    payoff = game_over_payoff(state, player)
    if payoff is not None:
        return head.terminal_equity(payoff)
    return float(evaluate_states(net, head, [state], player)[0][0])


def _slow_two_ply(net, head, after, mover):
    """2-ply by the definition: opponent's roll, its best 0-ply reply, our roll, our best 0-ply play."""
    total = 0.0
    for o, p in after.chance_outcomes():
        node = after.apply(o)
        replies = [t.afterstate for t in afterstates(node)]
        reply = max(replies, key=lambda s: _zero_ply(net, head, s, 1 - mover))
        if reply.is_terminal():
            total += p * _zero_ply(net, head, reply, mover)
            continue
        for o2, q in reply.chance_outcomes():
            ours = [t.afterstate for t in afterstates(reply.apply(o2))]
            total += p * q * max(_zero_ply(net, head, s, mover) for s in ours)
    return total


def test_two_ply_equals_the_slow_recursion_in_a_bear_off():
    #  X (on roll, 6-5): 1-pt x2, 3-pt x1, 5-pt x2     O: 2-pt x2, 4-pt x1, 6-pt x1 (its own frame)
    net, head = load_checkpoint(BUILTIN, BG)[:2]
    state = BG.from_points({1: 2, 3: 1, 5: 2}, {2: 2, 4: 1, 6: 1}, dice=(6, 5))
    mover = state.current_player
    for turn in afterstates(state):
        fast = two_ply(net, head, turn.afterstate, mover)
        assert fast == pytest.approx(_slow_two_ply(net, head, turn.afterstate, mover), abs=1e-5)


def test_the_filter_searches_deeper_only_the_plays_it_keeps():
    # X to play 3-1 at the start: 0-ply keeps the best 3, 1-ply the best 2 within 1.0 (whatever the network);
    # the rest stay at -inf, the kept ones hold their 1-ply (or 2-ply) values exactly
    net, head = load_checkpoint(BUILTIN, BG)[:2]
    state = BG.initial_state().apply(BG.roll_outcome(3, 1, opening=True))
    mover = state.current_player
    ts, eq0 = search_equities(net, head, state, 0, MoveFilter())
    kept = survivors(eq0, 3, np.inf)
    assert len(kept) == 3
    ts1, eq1 = search_equities(net, head, state, 1, MoveFilter(top=3))
    assert [t.actions for t in ts1] == [t.actions for t in ts]
    assert set(np.flatnonzero(np.isfinite(eq1))) == set(kept)
    for i in kept:
        assert eq1[i] == pytest.approx(lookahead_equity(net, head, ts[i].afterstate, mover), abs=1e-9)
    _, eq2 = search_equities(net, head, state, 2, MoveFilter(top=3, top1=2, within1=1.0))
    finalists = survivors(eq1, 2, 1.0)
    assert len(finalists) == 2
    assert set(np.flatnonzero(np.isfinite(eq2))) == set(finalists)
    for i in finalists:
        assert eq2[i] == pytest.approx(two_ply(net, head, ts[i].afterstate, mover), abs=1e-9)


def test_td_spec_options_build_the_filter_and_two_ply_defaults_to_gnubgs():
    assert "play_defaults" not in load_checkpoint(TD_TINY, BG)[3]["extra"]  # the defaults below are the agent's own
    agent = make_agent(f"td:{TD_TINY},ply=2", BG)
    assert (agent.ply, agent.move_filter) == (2, MoveFilter(top=8, within=0.16, top1=2, within1=0.04))
    agent = make_agent(f"td:{TD_TINY},ply=2,top=5,within1=0.1", BG)
    assert agent.move_filter == MoveFilter(top=5, within=0.16, top1=2, within1=0.1)
    assert make_agent(f"td:{TD_TINY},ply=1,top=4", BG).move_filter.top == 4


def test_the_shipped_network_plays_2_ply_with_its_wider_last_filter_unless_told_otherwise():
    agent = make_agent("td:builtin", BG)
    assert (agent.ply, agent.net.exact) == (2, True)
    assert agent.move_filter == MoveFilter(top=8, within=0.16, top1=5, within1=0.12)
    assert make_agent("td:builtin,top1=2,within1=0.04", BG).move_filter == MoveFilter(top=8, within=0.16)
    assert make_agent("td:builtin,ply=0", BG).ply == 0


def test_an_exported_network_carries_its_play_defaults(tmp_path):
    from selfplay.agents import AgentSpecError
    from training.td import export_network

    dest = export_network(BUILTIN, tmp_path / "net.pt", BG, "ply=2,top=4,exact=true")
    agent = make_agent(f"td:{dest}", BG)
    assert (agent.ply, agent.move_filter.top, agent.net.exact) == (2, 4, True)
    bare = make_agent(f"td:{dest},ply=0,exact=false", BG)  # the spec wins
    assert (bare.ply, bare.net.exact) == (0, False)
    with pytest.raises(AgentSpecError, match="has no option 'depth'"):
        export_network(BUILTIN, tmp_path / "bad.pt", BG, "depth=2")
    with pytest.raises(AgentSpecError, match="option exact='maybe' is not a boolean"):
        export_network(BUILTIN, tmp_path / "bad.pt", BG, "exact=maybe")
    assert not (tmp_path / "bad.pt").exists()


def test_evaluate_ranks_every_play_searched_first_and_values_a_dropped_play_at_its_ply():
    # X to play 3-1 at the start with ply 2, filter 3 then 2 within 1.0: the two finalists at 2-ply first,
    # the third 0-ply survivor at 1-ply, the rest at 0-ply; a dropped play's afterstate, asked before the
    # dice, is valued at 2-ply for the player about to roll (the analysis's played move)
    agent = make_agent("td:builtin,ply=2,top=3,within=10,top1=2,within1=1.0,exact=false", BG)
    net, head = agent.net, agent.head
    state = BG.initial_state().apply(BG.roll_outcome(3, 1, opening=True))
    mover = state.current_player
    ev = agent.evaluate(state)
    ts = afterstates(state)
    assert len(ev.turns) == len(ts) and len(ev.turn_plies) == len(ts)
    assert ev.turn_plies[:3] == (2, 2, 1) and set(ev.turn_plies[3:]) == {0}
    by_actions = {tuple(t.actions): t.afterstate for t in ts}
    for (actions, value), ply in zip(ev.turns, ev.turn_plies, strict=True):
        after = by_actions[actions]
        depth = {0: _zero_ply, 1: lookahead_equity, 2: two_ply}[ply]
        assert value == pytest.approx(depth(net, head, after, mover), abs=1e-6)  # float32 network rows
    searched = [v for (_, v), p in zip(ev.turns, ev.turn_plies, strict=True) if p == 2]
    assert ev.value == ev.turns[0][1] == max(searched)
    dropped = by_actions[ev.turns[-1][0]]
    before_dice = agent.evaluate(dropped)
    assert before_dice.value == pytest.approx(-two_ply(net, head, dropped, mover), abs=1e-9)


def test_best_plays_of_a_batch_are_each_nodes_own_best_afterstate():
    # best_plays goes through the game's afterstate batch; each node alone, through evaluate_states, must agree
    from games.testing import random_playout
    from training.td.lookahead import best_plays

    net, head = load_checkpoint(BUILTIN, BG)[:2]
    net.exact = True
    states, _ = random_playout(BG, seed=3)
    nodes = [s for s in states if s.current_player in (0, 1)]
    assert {n.current_player for n in nodes} == {0, 1}
    for node, (after, eq) in zip(nodes, best_plays(net, head, nodes), strict=True):
        ts = [t.afterstate for t in afterstates(node)]
        own, _ = evaluate_states(net, head, ts, node.current_player)
        j = int(np.argmax(own))
        assert after.boards == ts[j].boards and eq == pytest.approx(float(own[j]), abs=1e-6)
