"""Alpha-beta: finds a shot depth 1 misses, keeps the mover's sign through multi-jumps, beats random."""

import pytest

import games
from selfplay.agents import AgentSpecError, make_agent
from selfplay.baselines.alphabeta import AlphaBetaAgent, AlphaBetaConfig

CHECKERS = games.make("checkers")


def search(fen_text, depth, seed=0):
    return AlphaBetaAgent(CHECKERS, AlphaBetaConfig(depth=depth), seed=seed).search(CHECKERS.from_fen(fen_text))


def test_finds_a_two_for_one_shot_that_depth_one_misses():
    #     +-----------------+
    #   8 |   .   b   .   . |   1-4       7-10! gives a man: White must take it, 14x7 or 15x6,
    #   7 | .   .   b   .   |   5-8       and either way Black's 2 jumps both white men
    #   6 |   .   .   .   . |   9-12      (2x11x18 or 2x9x18): White has nothing left.
    #   5 | .   w   w   .   |  13-16
    #   4 |   .   .   .   . |  17-20
    fen = "B:W14,15:B2,7"
    state = CHECKERS.from_fen(fen)
    shallow = search(fen, 1)
    assert state.action_to_string(shallow["action"]) != "7-10"  # depth 1 only sees the lost man
    deep = search(fen, 3)
    assert state.action_to_string(deep["action"]) == "7-10"
    assert deep["value"] > 0.95  # a forced win, not just material
    for reply in games.turns(state.apply(deep["action"])):
        after = reply.afterstate
        finish = AlphaBetaAgent(CHECKERS, AlphaBetaConfig(depth=1), seed=0).search(after)
        assert finish["value"] > 0.95


def test_a_multi_jump_keeps_the_movers_sign():
    #   7 | .   b   .   .   |   5-8       after 6x15 Black jumps again: 15x22x31 takes two more
    #   6 |   .   w   .   . |   9-12      (18, 26) and crowns, 15x24 takes one (19). The choice
    #   4 |   .   w   w   . |  17-20      is Black's, so its value must not be negated.
    #   2 |   .   w   .   . |  25-28
    state = CHECKERS.from_fen("B:W10,18,19,26:B6")
    mid = state.apply(state.legal_actions()[0])
    assert mid.current_player == 0
    for depth in (1, 2):
        agent = AlphaBetaAgent(CHECKERS, AlphaBetaConfig(depth=depth), seed=0)
        assert mid.action_to_string(agent.act(mid)) == "15x22"
        assert agent.search(mid)["value"] > 0  # Black is ahead, seen from Black (the mover)


def test_same_seed_same_game_and_the_value_is_from_the_movers_view():
    def game_actions(seed):
        a = make_agent("alphabeta:depth=3", CHECKERS, seed=seed)
        b = make_agent("alphabeta:depth=2", CHECKERS, seed=seed + 1)
        state, actions = CHECKERS.initial_state(), []
        while not state.is_terminal() and len(actions) < 40:
            action = (a if state.current_player == 0 else b).act(state)
            actions.append(action)
            state = state.apply(action)
        return actions

    assert game_actions(5) == game_actions(5)
    ahead = CHECKERS.from_fen("W:W30:B1,2,K20")  # White to move, a man down twice
    assert make_agent("alphabeta:depth=2", CHECKERS, seed=0).evaluate(ahead).value < 0


def _score_vs_random(depth, n_games, seed=0):
    wins = 0
    for g in range(n_games):
        side = g % 2
        ab = make_agent(f"alphabeta:depth={depth}", CHECKERS, seed=seed + g)
        rnd = make_agent("random", CHECKERS, seed=seed + 1000 + g)
        state = CHECKERS.initial_state()
        while not state.is_terminal():
            state = state.apply((ab if state.current_player == side else rnd).act(state))
        wins += state.winner() == side
    return wins


def test_depth_two_beats_random():
    assert _score_vs_random(depth=2, n_games=20) >= 19


def test_depth_four_beats_random_in_95_of_100_games():
    assert _score_vs_random(depth=4, n_games=100) >= 95


def test_time_limited_search_and_specs():
    agent = make_agent("alphabeta:time=0.05", CHECKERS, seed=0)
    state = CHECKERS.initial_state()
    assert agent.act(state) in state.legal_actions()
    assert agent.depth_reached >= 1
    both = make_agent("alphabeta:depth=2,time=5", CHECKERS, seed=0)
    both.act(state)
    assert both.depth_reached == 2
    for bad, problem in [
        ("alphabeta:depth=x", "option depth='x' is not an int"),  # the option typed, in English (issue 43)
        ("alphabeta:depth=0", "option depth='0' must be >= 1"),
        ("alphabeta:time=-1", "option time='-1' must be > 0"),
        ("alphabeta:time=nan", "option time='nan' is not a finite number"),
        ("alphabeta:width=3", "no option 'width'"),
        ("alphabeta:foo", "no positional argument"),
    ]:
        with pytest.raises(AgentSpecError, match=problem):
            make_agent(bad, CHECKERS, seed=0)


def test_works_on_another_game_without_a_heuristic():
    ttt = games.make("tictactoe")
    agent = make_agent("alphabeta:depth=9", ttt, seed=0)
    # X: a3 b3, O: a1 b1; X to move wins with c3 (id 2)
    state = ttt.initial_state()
    for a in (0, 6, 1, 7):
        state = state.apply(a)
    assert agent.act(state) == 2
    assert agent.evaluate(state).value > 0.95


def _plain_negamax(state, depth, ply):
    """Reference: full-width negamax, no pruning, no table, same conventions as the agent."""
    if depth == 0:
        return CHECKERS.heuristic(state)
    player = state.current_player
    best = -2.0
    for a in state.legal_actions():
        child = state.apply(a)
        if child.is_terminal():
            v = child.returns()[player] * (1 - 1e-4 * (ply + 1))
        elif child.current_player == player:
            v = _plain_negamax(child, depth, ply + 1)
        else:
            v = -_plain_negamax(child, depth - 1, ply + 1)
        best = max(best, v)
    return best


def test_alpha_beta_values_equal_plain_negamax_on_midgame_positions():
    from games.testing import random_playout

    checked = 0
    for seed in range(12):
        states, _ = random_playout(CHECKERS, seed)
        for s in states[30::40]:
            if s.is_terminal():
                continue
            for depth in (1, 2, 3):
                got = AlphaBetaAgent(CHECKERS, AlphaBetaConfig(depth=depth), seed=seed).search(s)["value"]
                assert got == pytest.approx(_plain_negamax(s, depth, 0), abs=1e-6), (s.to_fen(), depth)
            checked += 1
    assert checked >= 10
