"""Cubeful checker play (`td:...,plays=cubeful`, training/td/cubeful.py): hand-traced match and money values.

A stub network says fixed cubeless probabilities for two chosen afterstates of one roll (and a
hopeless position for every other play), so each value below is the formula worked by hand:

- DMP (1-away/1-away, post-Crawford; the cube is dead): the match-winning chance is P(win), gammons
  count for nothing; normalised match equity = 2 MWC − 1.
- 2-away/1-away post-Crawford, the trailer to play: the 1-away leader is on roll at the afterstate
  and cannot double usefully, the trailer's cube (its automatic double) is live; Janowski in MWC.
- money: Janowski's cubeful equity (x = 0.68 in contact) for the opponent on roll, centred, owned by
  it, owned by the mover; points per unit of cube.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

import games
from games.agent import AgentSpecError
from games.backgammon.equity import MatchEquityTable, equity_to_mwc
from selfplay.agents import canonical_spec, make_agent
from training.td.agent import TDAgent
from training.td.cube import probabilities
from training.td.cubeful import CubefulValues
from training.td.heads import Head
from training.td.lookahead import (
    afterstates,
    encode,
    evaluate_states,
    forward,
    lookahead_equity,
    outputs,
    past_cube,
)
from training.td.network import TDNetwork
from training.td.options import agent_options
from training.td.search import MoveFilter, search_plies, two_ply

START = {6: 5, 8: 3, 13: 5, 24: 2}
HEAD = Head("levels", 3.0)
X = 0.68  # gnubg's cube efficiency in contact (games.backgammon.equity.CONTACT_X)


def levels(win: float, win_gammon: float = 0.0, lose_gammon: float = 0.0) -> list[float]:
    """The levels head's outputs (P(>=1..3), P(<=-1..-3)) of the mover's cubeless probabilities (no backgammons)."""
    return [win, win_gammon, 0.0, 1.0 - win, lose_gammon, 0.0]


class TableNet(TDNetwork):
    """A levels 'network' saying fixed outputs for the rows it was told (keyed by their encoding), `rest` elsewhere."""

    def __init__(self, inputs: int, table: dict[bytes, list[float]], rest: list[float]):
        super().__init__(inputs, [1], HEAD.n)
        self.table, self.rest = table, rest

    def forward_np(self, x: np.ndarray) -> list[np.ndarray]:
        """[x, outputs [N, 6]] looked up row by row."""
        out = np.array([self.table.get(row.astype(np.float32).tobytes(), self.rest) for row in x])  # [N, 6]
        return [x, out]


def stub_agent(state, said: dict[int, list[float]], plays: str) -> tuple[TDAgent, list]:
    """A 0-ply td agent whose network says `said[i]` for the mover's play i at `state` (others: a 10 % position)."""
    mover = state.current_player
    ts = afterstates(state)
    rows = encode([ts[i].afterstate for i in said], mover)  # [k, D]
    table = {row.astype(np.float32).tobytes(): said[i] for row, i in zip(rows, said, strict=True)}
    net = TableNet(rows.shape[1], table, levels(0.1))
    return TDAgent(net, HEAD, ply=0, seed=0, plays=plays), ts


def values_of(agent: TDAgent, state, ts: list, which: list[int]) -> list[float]:
    """The agent's values of plays `which` (as indices of `ts`), matched by afterstate."""
    got, eq = agent.equities(state)
    by_key = {t.afterstate.key(): float(e) for t, e in zip(got, eq, strict=True)}
    return [by_key[ts[i].afterstate.key()] for i in which]


# Play 0 trades winning chances for gammons: 60 % wins, 40 % of all games gammons; play 1: 65 %, no gammons.
GAMMONISH, SAFE = levels(0.60, win_gammon=0.40), levels(0.65)


def test_at_dmp_gammons_count_for_nothing_so_the_match_rejects_the_gammonish_play():
    game = games.make("backgammon", match=3)
    state = game.from_points(START, START, dice=(3, 1), score=(2, 2))  # 1-away/1-away, post-Crawford
    said = {0: GAMMONISH, 1: SAFE}
    cubeless, _ = stub_agent(state, said, "cubeless")
    cubeful, ts = stub_agent(state, said, "cubeful")
    # Cubeless: 2p − 1 + P(gammon) = 0.2 + 0.4 = 0.6 against 2 * 0.65 − 1 = 0.3: the gammonish play.
    assert values_of(cubeless, state, ts, [0, 1]) == pytest.approx([0.6, 0.3], abs=1e-6)
    # DMP: MWC = P(win) (a gammon wins the match as a single game does; nobody can double): 0.60 and 0.65,
    # normalised 2 MWC − 1 = 0.2 and 0.3: the safe play.
    assert values_of(cubeful, state, ts, [0, 1]) == pytest.approx([0.2, 0.3], abs=1e-6)
    assert cubeful.choose(state)[0].afterstate.key() == ts[1].afterstate.key()
    assert cubeless.choose(state)[0].afterstate.key() == ts[0].afterstate.key()


def test_money_play_takes_the_gammonish_play_janowski_by_hand():
    game = games.make("backgammon", cube="money", jacoby=False)
    state = game.from_points(START, START, dice=(3, 1))
    cubeful, ts = stub_agent(state, {0: GAMMONISH, 1: SAFE}, "cubeful")
    # The opponent rolls next with p = 1 − P(our win), centred cube, x = 0.68. Janowski (games.backgammon.equity):
    #   take = (L − ½)/(W + L + ½), cash = (L + 1)/(W + L + ½), live linear from (take, −1) to (cash, +1),
    #   dead = p (W + L) − L, cubeful = x live + (1 − x) dead.
    # Gammonish: p = 0.4, W = 1, L = 1 + 0.4/0.6 = 5/3: take = (7/6)/(19/6) = 7/19, cash = (8/3)/(19/6) = 16/19,
    #   live = −1 + 2 (0.4 − 7/19)/(9/19) = −1 + 2 * 0.6/9 = −13/15, dead = 0.4 * 8/3 − 5/3 = −0.6,
    #   cubeful = 0.68 * −13/15 + 0.32 * −0.6 = −0.781333: we get +0.781333.
    # Safe: p = 0.35, W = L = 1: take = 0.2, cash = 0.8, live = −1 + 2 * 0.15/0.6 = −0.5, dead = −0.3,
    #   cubeful = 0.68 * −0.5 + 0.32 * −0.3 = −0.436: we get +0.436. (p is below its doubling window: no double.)
    gammonish = 0.68 * (-13 / 15) + 0.32 * -0.6
    assert values_of(cubeful, state, ts, [0, 1]) == pytest.approx([-gammonish, 0.436], abs=1e-6)
    assert cubeful.choose(state)[0].afterstate.key() == ts[0].afterstate.key()


@pytest.mark.parametrize(
    "cube_value, cube_owner, expected",
    [
        # Safe play (opponent on roll with p = 0.35, W = L = 1, take 0.2, cash 0.8, dead −0.3):
        (1, None, 0.436),  # centred: live −0.5 (above)
        # the opponent owns the cube: knots (0, −1), (cash 0.8, +1), (1, +1): live = −1 + 2 * 0.35/0.8 = −0.125,
        # cubeful = 0.68 * −0.125 + 0.32 * −0.3 = −0.181
        (2, 1, 0.181),
        # we own it: knots (0, −1), (take 0.2, −1), (1, +1): live = −1 + 2 * 0.15/0.8 = −0.625,
        # cubeful = 0.68 * −0.625 + 0.32 * −0.3 = −0.521
        (2, 0, 0.521),
    ],
)
def test_money_value_depends_on_who_owns_the_cube(cube_value, cube_owner, expected):
    game = games.make("backgammon", cube="money", jacoby=False)
    state = game.from_points(START, START, dice=(3, 1), cube_value=cube_value, cube_owner=cube_owner)
    cubeful, ts = stub_agent(state, {1: SAFE}, "cubeful")
    # points per unit of cube (normalised: the same at cube 2), against the cubeless 2 * 0.65 − 1 = 0.3
    assert values_of(cubeful, state, ts, [1]) == pytest.approx([expected], abs=1e-6)


def test_two_away_one_away_post_crawford_the_leaders_gammons_cost_the_trailer_nothing():
    game = games.make("backgammon", match=3)
    state = game.from_points(START, START, dice=(3, 1), score=(1, 2))  # we (X) trail 2-away, O leads 1-away
    # Play 0 wins 40 % and loses 30 % of all games as gammons; play 1 wins 36 %, no gammons either side.
    risky, safe = levels(0.40, lose_gammon=0.30), levels(0.36)
    said = {0: risky, 1: safe}
    cubeless, _ = stub_agent(state, said, "cubeless")
    cubeful, ts = stub_agent(state, said, "cubeful")
    # Cubeless: 2 * 0.4 − 1 − 0.3 = −0.5 against 2 * 0.36 − 1 = −0.28: the safe play.
    assert values_of(cubeless, state, ts, [0, 1]) == pytest.approx([-0.5, -0.28], abs=1e-6)
    # O (1-away) on roll, p = O's P(win). Its cube is dead (winning 1 point wins it the match); ours is live
    # (post-Crawford we double at once). From O's side, MET post-Crawford: O wins anything -> 1; O loses a
    # single -> DMP = post[0] = 0.5; O loses a gammon -> 0 (we have none here): lose = 0.5, win = 1.
    # Our double of the 2-cube: O takes iff p >= (drop − lose2)/(win2 − lose2) = (0.5 − 0)/(1 − 0) = 0.5.
    # Knots (0, 0.5), (0.5, 0.5), (1, 1): live(p) = p for p >= 0.5; dead = p + (1 − p) 0.5.
    #   risky: p = 0.6: live 0.6, dead 0.8, O's MWC 0.68 * 0.6 + 0.32 * 0.8 = 0.664: ours 0.336
    #   safe:  p = 0.64: live 0.64, dead 0.82, O's MWC 0.68 * 0.64 + 0.32 * 0.82 = 0.6976: ours 0.3024
    # Normalised at our 2-away/1-away, cube 1: winning 1 -> 0.5, losing it -> 0: equity = 4 MWC − 1.
    assert MatchEquityTable.load().post[0] == 0.5
    assert values_of(cubeful, state, ts, [0, 1]) == pytest.approx([4 * 0.336 - 1, 4 * 0.3024 - 1], abs=1e-6)
    assert cubeful.choose(state)[0].afterstate.key() == ts[0].afterstate.key()
    assert cubeless.choose(state)[0].afterstate.key() == ts[1].afterstate.key()


def test_one_ply_replies_maximise_the_opponents_own_cubeful_value():
    # A seeded random network (levels head): the 1-ply cubeful value is the mean over the opponent's rolls of
    # our value after the reply that is best for the opponent by its own cubeful value (the slow way here).
    game = games.make("backgammon", match=5)
    rng = np.random.default_rng(3)
    net = TDNetwork(game.observation_shape[0], [8], HEAD.n)
    for layer in net.layers:
        layer.weight.data[:] = torch.tensor(rng.normal(0, 0.3, layer.weight.shape))
    state = game.from_points(START, START, dice=(6, 4), score=(3, 1), cube_value=2, cube_owner=1)
    mover = state.current_player
    after = afterstates(state)[0].afterstate
    cubeful = CubefulValues.at(state, mover)
    assert cubeful.score is not None and cubeful.owner == 1 and cubeful.cube == 2

    def value(s, maker: int) -> float:
        probs = probabilities(HEAD, outputs(forward(net, [s], maker))[0].astype(np.float64))
        return cubeful.leaf(probs, s.boards, maker)

    node = past_cube(after)  # the opponent owns the cube: it rolls (the lookahead never doubles)
    slow = 0.0
    for o, p in node.chance_outcomes():
        replies = [t.afterstate for t in afterstates(node.apply(o))]
        best = max(value(s, 1 - mover) for s in replies)  # the opponent's best reply, by its own value
        slow -= p * best  # antisymmetric: our value is the negation of the opponent's (checked below)
    # Normalised match equities are antisymmetric: our MWC and the opponent's, each from its own value, sum to 1.
    theirs = value(replies[0], 1 - mover)
    ours = equity_to_mwc(-theirs, cubeful.score, 2) + equity_to_mwc(theirs, cubeful.score.flipped(), 2)
    assert ours == pytest.approx(1.0, abs=1e-9)
    fast = lookahead_equity(net, HEAD, after, mover, cubeful)
    assert fast == pytest.approx(slow, abs=1e-6)
    assert fast != pytest.approx(lookahead_equity(net, HEAD, after, mover), abs=1e-3)  # the cube and score matter


def test_plays_option_parses_and_keeps_td_builtins_identity():
    assert str(canonical_spec("td:builtin")) == "td:builtin"
    assert str(canonical_spec("td:builtin,plays=cubeful,ply=0")) == "td:builtin,plays=cubeful,ply=0"
    money = games.make("backgammon", cube="money")
    assert make_agent("td:builtin", money, seed=0).plays == "cubeless"
    agent = make_agent("td:builtin,ply=0,plays=cubeful", money, seed=0)
    assert agent.plays == "cubeful" and not agent.plays_afterstate_values()
    assert agent_options(plays="cubeful")["plays"] == "cubeful"
    with pytest.raises(AgentSpecError) as err:
        make_agent("td:builtin,plays=cubefull", money, seed=0)
    assert str(err.value) == "agent 'td': plays must be one of cubeless, cubeful, got 'cubefull'"


def test_cubeful_play_without_a_cube_is_the_cubeless_play():
    game = games.make("backgammon")
    state = game.from_points(START, START, dice=(3, 1))
    assert CubefulValues.at(state, 0) is None
    a, b = (make_agent(f"td:builtin,ply=0,plays={p}", game, seed=0) for p in ("cubeless", "cubeful"))
    assert np.array_equal(a.equities(state)[1], b.equities(state)[1])


def test_two_ply_cubeful_finalists_are_valued_at_two_ply_with_the_roots_cube():
    # A small bear-off in a 5-point match (X 2-away, O 4-away, O owns the 2-cube): the 2-ply search values each
    # finalist with `two_ply` under the root's cube, equal to the slow recursion by the definition (each side's
    # choice by its own cubeful 0-ply value, one state at a time), and the cube changes those values.
    game = games.make("backgammon", match=5)
    rng = np.random.default_rng(5)
    net = TDNetwork(game.observation_shape[0], [8], HEAD.n)
    for layer in net.layers:
        layer.weight.data[:] = torch.tensor(rng.normal(0, 0.3, layer.weight.shape))
    state = game.from_points(
        {1: 2, 3: 1, 5: 2, 6: 2}, {2: 2, 4: 1, 5: 2, 6: 1}, dice=(2, 1), score=(3, 1), cube_value=2, cube_owner=1
    )
    mover = state.current_player
    cubeful = CubefulValues.at(state, mover)
    ts, eq, plies, final = search_plies(net, HEAD, state, 2, MoveFilter(top=3, top1=2, within1=9.0), cubeful)
    searched = np.flatnonzero(plies == 2)
    assert len(searched) == 2

    def zero_ply(s, player: int) -> float:
        """`player`'s cubeful 0-ply value of one state it made (exact where the game is over), node by node."""
        return float(evaluate_states(net, HEAD, [s], player, cubeful)[0][0])

    def slow_two_ply(after) -> float:
        """The opponent's roll, its best reply by its own cubeful value, our roll, our best play by ours."""
        total = 0.0
        theirs = past_cube(after)
        for o, p in theirs.chance_outcomes():
            reply = max((t.afterstate for t in afterstates(theirs.apply(o))), key=lambda s: zero_ply(s, 1 - mover))
            if reply.is_terminal() or reply.cube.game_result is not None:
                total -= p * zero_ply(reply, 1 - mover)
                continue
            ours = past_cube(reply)
            for o2, q in ours.chance_outcomes():
                total += p * q * max(zero_ply(t.afterstate, mover) for t in afterstates(ours.apply(o2)))
        return total

    for i in searched:
        assert eq[i] == pytest.approx(two_ply(net, HEAD, ts[i].afterstate, mover, cubeful), abs=1e-9)
        assert eq[i] != pytest.approx(two_ply(net, HEAD, ts[i].afterstate, mover), abs=1e-3)
    best = searched[np.argmax(eq[searched])]
    assert eq[best] == pytest.approx(slow_two_ply(ts[best].afterstate), abs=1e-6)  # one: the slow way takes seconds
