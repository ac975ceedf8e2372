"""Cube decisions by agents: the simple policy, every agent kind in cube games, td's and gnubg's decisions.

Ground truth: the last-roll rules (a dead cube without gammons: double above 50 %, take with
25 %), with the winning chance counted exactly over the 36 rolls by the engine; the Keith count
(Tom Keith, "The Keith Count", bkgm.com) for a gammonless race; gnubg 1.07 itself, whose 0-ply
cube analysis of its own probabilities our Janowski/MET code must reproduce.
"""

import numpy as np
import pytest

import games
from games.agent import RandomAgent, simple_cube_action
from games.backgammon import BEAVER, DOUBLE, DROP, ROLL, TAKE
from games.backgammon.equity import Probabilities, analyse, pips, position_efficiency
from selfplay.agents import AGENT_KINDS, AgentSpecError, make_agent
from selfplay.arena.match import play_game
from selfplay.baselines.gnubg import GnubgAgent, cube_info, find_gnubg, gnubg_board, gnubg_cube_words
from tests.gnubg_testing import needs_gnubg
from training.td.cube import cube_analysis, preroll_outputs, probabilities
from training.td.heads import Head
from training.td.network import TDNetwork

MONEY = games.make("backgammon", cube="money")
MATCH3 = games.make("backgammon", match=3)


@pytest.fixture(scope="module")
def td():
    return make_agent("td:builtin", MONEY, seed=0)


def win_chance_this_roll(state) -> float:
    """The exact chance that the player on roll bears off all its checkers with this roll (36 rolls counted)."""
    chance = state.apply(ROLL) if state.cube_decision == "double" else state
    total = 0.0
    for outcome, p in chance.chance_outcomes():
        rolled = chance.apply(outcome)
        if any(t.afterstate.game_result is not None for t in rolled.plays()):
            total += p
    return total


# Last-roll positions, X (player 0) on roll; O has one checker on its 1-point and bears off next.
#   X: checkers on its 4- and 3-points   -> 17/36 win: no double (the cube is dead: 50 % needed)
#   X: two checkers on its 2-point       -> 26/36 win: double, and O takes (it has 28 % > 25 %)
#   X: checkers on its 2- and 1-points   -> 36/36: double, O drops
LAST_ROLLS = [({4: 1, 3: 1}, 17 / 36, ROLL), ({2: 2}, 26 / 36, DOUBLE), ({2: 1, 1: 1}, 1.0, DOUBLE)]


def textbook_reply(p: float) -> int:
    """The reply to a last-roll double that wins with p (no gammons, beavers on)."""
    return BEAVER if p < 0.5 else TAKE if p < 0.75 else DROP


# -- the contract and the simple policy -----------------------------------------------------------


def test_simple_policy_never_doubles_and_always_takes():
    s = MONEY.from_points({6: 5, 8: 3, 13: 5, 24: 2}, {6: 5, 8: 3, 13: 5, 24: 2})
    assert s.cube_decision == "double" and s.legal_actions() == [ROLL, DOUBLE]
    assert simple_cube_action(s) == ROLL
    offered = s.apply(DOUBLE)
    assert offered.cube_decision == "take" and simple_cube_action(offered) == TAKE
    for spec in ("random", "pubeval", "alphabeta:depth=1", "mcts:sims=2", "td:builtin,cube=none"):
        agent = make_agent(spec, MONEY, seed=1)
        assert agent.act(s) == ROLL and agent.act(offered) == TAKE, spec
    assert RandomAgent(0).policy(s) == {ROLL: 1.0}


PLAYABLE = {
    "random": "random",
    "alphabeta": "alphabeta:depth=1",
    "mcts": "mcts:sims=2",
    "pubeval": "pubeval",
    "td": "td:builtin,ply=0",  # the 2-ply default plays the same cube code: test_td_at_its_default_plays_a_match
    "gnubg": "gnubg:ply=0",
}
REFUSED = {  # kind -> a spec; refused for the cube game before any file is read
    "minimax": "minimax",
    "tabular": "tabular:no-such.npz",
    "az": "az:no-such.pt",
    "dqn": "dqn:no-such.pt",
    "reinforce": "reinforce:no-such.pt",
    "ppo": "ppo:no-such.pt",
    "muzero": "muzero:no-such.pt",
}


def test_every_agent_kind_is_listed_here():
    assert set(PLAYABLE) | set(REFUSED) == set(AGENT_KINDS)


@pytest.mark.parametrize("game", [MONEY, MATCH3], ids=["money", "match3"])
@pytest.mark.parametrize("kind", sorted(PLAYABLE))
def test_agent_kind_plays_a_money_game_and_a_match(kind, game):
    if kind == "gnubg" and find_gnubg() is None:
        pytest.skip("GNU Backgammon (gnubg) is not installed")
    check_plays_a_whole_game(PLAYABLE[kind], game)


def check_plays_a_whole_game(spec: str, game) -> None:
    """`spec` plays a whole money game or match against td:builtin at 0-ply (fast; its cube decisions are
    the same code at every ply) and the result is a decided, zero-sum payoff."""
    agent = make_agent(spec, game, seed=3)
    opponent = make_agent("td:builtin,ply=0", game, seed=4)
    try:
        record = play_game(game, [agent, opponent], seed=11)
    finally:
        agent.close()
    assert record.result in ("1-0", "0-1")
    assert sorted(record.payoffs) == sorted((-record.payoffs[0], record.payoffs[0])) and record.payoffs[0] != 0
    if game.cube.match_length:
        assert abs(record.payoffs[0]) == 1.0  # a match pays one match win


@pytest.mark.slow
@pytest.mark.parametrize("game", [MONEY, MATCH3], ids=["money", "match3"])
def test_td_at_its_default_plays_a_money_game_and_a_match(game):
    """td:builtin as shipped (2-ply) through a whole money game and 3-point match (minutes: a slow test)."""
    check_plays_a_whole_game("td:builtin", game)


@pytest.mark.parametrize("kind", sorted(REFUSED))
def test_agent_kind_without_a_cube_model_is_refused_in_one_line(kind):
    for game in (MONEY, MATCH3):
        with pytest.raises(AgentSpecError) as e:
            make_agent(REFUSED[kind], game)
        assert "\n" not in str(e.value) and kind in str(e.value)


def test_td_cube_option_is_checked():
    with pytest.raises(AgentSpecError, match="cube must be one of janowski, none"):
        make_agent("td:builtin,cube=sometimes", MONEY)


# -- td: from the network to the decision ---------------------------------------------------------


@pytest.mark.parametrize(("own", "p", "action"), LAST_ROLLS)
def test_td_last_roll_decisions_follow_the_textbook(td, own, p, action):
    state = MONEY.from_points(own, {1: 1})
    assert win_chance_this_roll(state) == pytest.approx(p)
    assert position_efficiency(state.boards[0], state.boards[1]) == 0.0  # the last roll: a dead cube
    net_p = probabilities(td.head, preroll_outputs(td.net, td.head, state)).win
    assert net_p == pytest.approx(p, abs=0.02)  # exact where the roll bears off; the network elsewhere
    assert td.act(state) == action
    # O takes with more than 25 %, drops with less, and beavers when it is the favourite (beavers are on).
    assert td.act(state.apply(DOUBLE)) == textbook_reply(p)


def test_td_beavers_a_bad_double(td):
    # X doubles a last roll it wins 17/36 of the time: O's equity after taking is positive, so O beavers.
    offered = MONEY.from_points({4: 1, 3: 1}, {1: 1}, double_offered=True)
    assert BEAVER in offered.legal_actions() and td.act(offered) == BEAVER


def test_td_evaluation_at_a_cube_decision_carries_the_analysis(td):
    state = MONEY.from_points({2: 2}, {1: 1})
    e = td.evaluate(state)
    p = 26 / 36
    assert e.cube_units == "points" and e.cube_decision == "double, take"
    assert e.cube["double, drop"] == 1.0
    assert e.cube["no double"] == pytest.approx(2 * p - 1, abs=0.04)  # dead cube: 2p - 1
    assert e.cube["double, take"] == pytest.approx(2 * (2 * p - 1), abs=0.08)
    assert e.value == pytest.approx(e.cube["double, take"]) and e.top[0][0] == DOUBLE
    taker = td.evaluate(state.apply(DOUBLE))
    assert taker.value == pytest.approx(-e.cube["double, take"]) and taker.top[0][0] == TAKE


def _levels_net(outputs: list[float]) -> tuple[TDNetwork, Head]:
    """A levels-head network that says `outputs` (P(>=1..3), P(<=-1..-3)) for every position."""
    head = Head("levels", 3.0)
    net = TDNetwork(204, [4], head.n)
    for layer in net.layers:
        layer.weight.data.zero_()
        layer.bias.data.zero_()
    logits = np.log(np.array(outputs) / (1 - np.array(outputs)))
    net.layers[-1].bias.data[:] = __import__("torch").tensor(logits, dtype=__import__("torch").float32)
    return net, head


def test_td_levels_head_is_too_good_to_redouble_a_gammonish_position():
    # After the roll X wins 90 % (60 % gammons), O none: X owns the cube at 2 and plays on for the gammon.
    #   O: 3 checkers on the bar against a closed board (drawn: X's 1..6 points made).
    net, head = _levels_net([0.9, 0.6, 0.01, 0.1, 0.001, 0.0005])
    state = MONEY.from_points({1: 2, 2: 2, 3: 2, 4: 2, 5: 3, 6: 4}, {25: 3, 13: 10, 12: 2}, cube_value=2, cube_owner=0)
    probs = probabilities(head, preroll_outputs(net, head, state))
    assert probs.win == pytest.approx(0.9, abs=1e-3) and probs.win_gammon == pytest.approx(0.6, abs=1e-3)
    a = cube_analysis(net, head, state)
    assert a.decision == "too good to double, drop"
    # The same network without the gammon: a double, and O should drop.
    net2, head2 = _levels_net([0.9, 0.001, 0.0005, 0.1, 0.001, 0.0005])
    assert cube_analysis(net2, head2, state).decision == "double, drop"


def test_td_match_decision_uses_the_score():
    # Post-Crawford, X trails 3-away against 1-away: X doubles at once, even in the opening position.
    game = games.make("backgammon", match=5)
    agent = make_agent("td:builtin", game, seed=0)
    start = {6: 5, 8: 3, 13: 5, 24: 2}
    trailer = game.from_points(start, start, score=(2, 4))
    assert trailer.cube_decision == "double" and agent.act(trailer) == DOUBLE
    assert agent.evaluate(trailer).cube_units == "mwc"
    # The same board at 0-0: no double.
    assert agent.act(game.from_points(start, start)) == ROLL
    # The 1-away leader post-Crawford never doubles, even with a sure win: winning 1 point wins the match.
    leader = game.from_points({1: 1}, {6: 15}, score=(4, 2))
    assert leader.cube_decision == "double" and agent.act(leader) == ROLL


# -- gnubg: its own decisions, and ours against its arithmetic ------------------------------------


@needs_gnubg
def test_gnubg_cube_words():
    assert gnubg_cube_words("Too good to redouble, pass") == (False, "drop")
    assert gnubg_cube_words("Redouble, take") == (True, "take")
    assert gnubg_cube_words("No double, beaver") == (False, "beaver")


@needs_gnubg
@pytest.mark.parametrize(("own", "p", "action"), LAST_ROLLS)
def test_gnubg_last_roll_decisions_follow_the_textbook(gnubg, own, p, action):
    agent = GnubgAgent(gnubg=gnubg)
    state = MONEY.from_points(own, {1: 1})
    assert agent.act(state) == action
    assert agent.act(state.apply(DOUBLE)) == textbook_reply(p)


def keith_count(board: tuple[int, ...]) -> int:
    """Tom Keith's count: pips, +2 per checker on the 1-point beyond one, +1 per checker on the 2-point beyond
    one, +1 per checker on the 3-point beyond three, +1 per empty 4-, 5- or 6-point."""
    return (
        pips(board)
        + 2 * max(0, board[1] - 1)
        + max(0, board[2] - 1)
        + max(0, board[3] - 3)
        + sum(1 for p in (4, 5, 6) if board[p] == 0)
    )


# Gammonless races, X on roll (each side's points in its own frame):
#   X 71 pips: 6-5-4 points 3 each, 3 and 2 points 2 each, two on the 8   (Keith 73, x 8/7 = 83.4)
#   O 78 pips: the same home board, one each on the 11 and 12            (Keith 80): 2 <= 3.4 <= 4: double, take
#   O 74 pips: the same home, one each on 9 and 10                        (Keith 76): 7.4 > 4: no double
RACES = [
    ({6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 8: 2}, {6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 11: 1, 12: 1}, "double", "take"),
    ({6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 8: 2}, {6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 9: 1, 10: 1}, "roll", "take"),
]


@needs_gnubg
@pytest.mark.parametrize(("own", "opp", "double", "reply"), RACES)
def test_keith_count_races_and_gnubg_agree(gnubg, own, opp, double, reply):
    state = MONEY.from_points(own, opp)
    lead = keith_count(state.boards[0]) * 8 / 7 - keith_count(state.boards[1])
    assert (lead <= 4) == (double == "double") and (lead >= 2) == (reply == "take")
    agent = GnubgAgent(gnubg=gnubg)
    assert state.action_to_string(agent.act(state)) == double
    assert state.action_to_string(agent.act(state.apply(DOUBLE))) == reply


@needs_gnubg
def test_gnubg_is_too_good_to_redouble_with_the_gammon(gnubg):
    # X owns the cube at 2; O has three checkers on the bar against X's closed board, none off.
    state = MONEY.from_points({1: 2, 2: 2, 3: 2, 4: 2, 5: 3, 6: 4}, {25: 3, 13: 10, 12: 2}, cube_value=2, cube_owner=0)
    e = GnubgAgent(gnubg=gnubg).evaluate(state)
    assert e.cube_decision.startswith("too good to redouble") and e.top[0][0] == ROLL
    assert e.cube["no double"] > e.cube["double, drop"] == 2.0


@needs_gnubg
def test_gnubg_knows_the_match_score(gnubg):
    # The opening position: no double at 0-0; post-Crawford the 3-away trailer doubles at once.
    game = games.make("backgammon", match=5)
    start = {6: 5, 8: 3, 13: 5, 24: 2}
    agent = GnubgAgent(gnubg=gnubg)
    assert agent.act(game.from_points(start, start)) == ROLL
    assert agent.act(game.from_points(start, start, score=(2, 4))) == DOUBLE
    assert cube_info(game.from_points(start, start, score=(2, 4)))["score"] == [2, 4]


POSITIONS = [
    ({6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 8: 2}, {6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 11: 1, 12: 1}),  # a race
    ({6: 2, 8: 3, 13: 5, 24: 2, 5: 3}, {6: 5, 8: 3, 13: 5, 24: 2}),  # contact, X a little ahead
    ({6: 5, 5: 2, 4: 2, 8: 3, 13: 3}, {6: 3, 8: 3, 13: 5, 24: 2, 25: 2}),  # gammonish
]


def _ours_and_gnubgs(gnubg, state):
    agent = GnubgAgent(gnubg=gnubg)
    probs = Probabilities(*gnubg.probabilities(gnubg_board(state), agent.ec, cube_info(state)))
    ours = analyse(state, probs, position_efficiency(state.boards[0], state.boards[1]))
    theirs = agent.cube_analysis(state)
    return ours, theirs


@needs_gnubg
@pytest.mark.parametrize("pos", POSITIONS)
@pytest.mark.parametrize(("cube", "owner"), [(1, None), (2, 0)])
def test_our_money_janowski_equals_gnubgs_on_its_own_probabilities(gnubg, pos, cube, owner):
    state = MONEY.from_points(*pos, cube_value=cube, cube_owner=owner)
    ours, theirs = _ours_and_gnubgs(gnubg, state)
    _, nd, dt, dp = theirs["cube"]
    assert (ours.no_double / cube, ours.take / cube, ours.drop / cube) == pytest.approx((nd, dt, dp), abs=2e-4)
    assert gnubg_cube_words(theirs["action"])[0] == ours.should_double


@needs_gnubg
@pytest.mark.parametrize("pos", POSITIONS)
@pytest.mark.parametrize(
    ("score", "cube", "owner"),
    [
        ((0, 0), 1, None),
        ((3, 1), 1, None),
        ((4, 2), 2, 0),
        ((5, 5), 1, None),
        ((1, 3), 4, 0),
        ((6, 3), 1, None),
        ((2, 6), 1, None),
    ],
)
def test_our_match_cube_equals_gnubgs_on_its_own_probabilities(gnubg, pos, score, cube, owner):
    # 7-point match (scores: X's points, O's); (5, 5) is 2-away/2-away, valued dead as gnubg does;
    # (6, 3) and (2, 6) are post-Crawford: X the 1-away leader (its cube is dead), X the 5-away trailer.
    state = games.make("backgammon", match=7).from_points(*pos, cube_value=cube, cube_owner=owner, score=score)
    ours, theirs = _ours_and_gnubgs(gnubg, state)
    assert (ours.no_double, ours.take, ours.drop) == pytest.approx(theirs["mwc"][1:], abs=2e-4)


@needs_gnubg
def test_shipped_met_is_gnubgs_default_table(gnubg):
    from games.backgammon.equity import MatchEquityTable  # noqa: PLC0415

    met, theirs = MatchEquityTable.load(), gnubg.met(25)
    for i in range(25):
        for j in range(25):
            assert met.mwc(i + 1, j + 1) == pytest.approx(theirs["pre"][i][j], abs=1e-6)
        # gnubg's loader replaces the file's last post-Crawford entry (25-away: 0.00123) by 0.001181.
        assert met.post[i] == pytest.approx(theirs["post"][0][i], abs=1e-6 if i < 24 else 1e-4)


def test_a_cubeless_network_sees_a_cube_afterstate_as_the_cubeless_one():
    # td's cubeless networks read the first 204 units of a cube game's observation: after the same
    # play they must be the cubeless game's own afterstate units (the next cube decision is not seen).
    cubeless = games.make("backgammon")
    pos = ({6: 5, 8: 3, 13: 5, 24: 2}, {6: 5, 8: 3, 13: 5, 24: 2})
    for game in (MONEY, MATCH3):
        a = {t.afterstate.position_id(): t.afterstate for t in game.from_points(*pos, dice=(3, 1)).plays()}
        b = {t.afterstate.position_id(): t.afterstate for t in cubeless.from_points(*pos, dice=(3, 1)).plays()}
        assert a.keys() == b.keys()
        for key, after in a.items():
            assert after.cube_decision == "double"  # O may double before its roll
            assert np.array_equal(after.observation(0)[:204], b[key].observation(0))
