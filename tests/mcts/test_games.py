"""MCTS on the real engines: a checkers multi-jump, backgammon's forced choices; no game special-cased."""

import pytest

import games
from games import turns
from mcts import MCTSConfig, RolloutEvaluator, UniformEvaluator, search, search_batch
from tests.mcts.testgames import check_visit_invariants

needs_checkers = pytest.mark.skipif("checkers" not in games.names(), reason="checkers engine not registered")


@needs_checkers
@pytest.mark.parametrize("selection", ["uct", "puct"])
def test_checkers_the_only_good_move_is_a_multi_jump(selection):
    # Black to move (b = man, B = king; w / W for White):
    #     +-----------------+
    #   8 |   .   .   b   . |   1-4
    #   7 | .   W   w   .   |   5-8
    #   6 |   .   .   B   . |   9-12
    #   5 | .   .   .   .   |  13-16
    #     ...   (rows 4-1 empty)
    # The king's 11x2x9 takes both White pieces and wins; the man's 3x10 takes one and loses to 6x15x8.
    game = games.make("checkers")
    state = game.from_fen("B:WK6,7:BK11,3")
    jump, other = state.parse_move("11x2")[0], state.parse_move("3x10")[0]
    assert state.legal_actions() == sorted([jump, other])
    # Ground truth from the rules: every turn starting 11x2 wins at once; after 3x10 White wins at once.
    for t in turns(state):
        if t.actions[0] == jump:
            assert len(t.actions) == 2 and t.afterstate.is_terminal() and t.afterstate.returns()[0] == 1
        else:
            assert any(u.afterstate.is_terminal() and u.afterstate.returns()[1] == 1 for u in turns(t.afterstate))
    result = search(state, RolloutEvaluator(seed=0), MCTSConfig(num_simulations=300, selection=selection), seed=0)
    assert result.select_action() == jump
    mid = result.tree.root.child(jump)
    assert mid.player == 0  # Black decides again: the second jump of the same turn
    assert mid.visits == 1 + sum(mid.child_visits())  # its visits add up over the consecutive decision
    assert result.pv() == state.parse_move("11x2x9")
    assert result.q[result.actions.index(jump)] == 1.0 and result.q[result.actions.index(other)] == -1.0
    check_visit_invariants(result.tree.root)


@needs_checkers
def test_checkers_search_through_multi_jump_positions_keeps_consistent_counts():
    from games.testing import random_playout

    game = games.make("checkers")
    states, _ = random_playout(game, seed=4)
    # Positions just before a multi-jump continuation (the mover moves again next).
    picks = [
        s
        for s, nxt in zip(states, states[1:], strict=False)
        if s.current_player >= 0 and nxt.current_player == s.current_player
    ]
    assert picks, "the random game had no multi-jump"
    config = MCTSConfig(num_simulations=100, selection="puct")
    batched = search_batch(picks[:4], RolloutEvaluator(seed=1), config, seeds=range(len(picks[:4])))
    for r in batched:
        check_visit_invariants(r.tree.root)
        assert r.simulations == 100


needs_backgammon = pytest.mark.skipif("backgammon" not in games.names(), reason="backgammon engine not registered")


@needs_backgammon
@pytest.mark.parametrize("selection", ["uct", "puct"])
def test_backgammon_bear_off_choice_and_consecutive_checker_moves(selection):
    # X (player 0) to play 6-5 with its last two checkers on its 6- and 5-points; O has two left.
    #  +12-11-10--9--8--7-------6--5--4--3--2--1-+
    #  |                  |   | X  X             |
    # 6/off 5/off (either order) wins now; 6/1 first leaves a checker behind.
    game = games.make("backgammon")
    state = game.from_points({6: 1, 5: 1}, {6: 1, 4: 1}, dice=(6, 5), player=0)
    winning = {t.actions[0] for t in turns(state) if t.afterstate.is_terminal()}
    losing = set(state.legal_actions()) - winning
    assert winning == set(state.parse_move("6/off")) | set(state.parse_move("5/off")) and losing
    config = MCTSConfig(num_simulations=400, selection=selection)
    result = search(state, RolloutEvaluator(seed=0), config, seed=0)
    assert result.select_action() in winning
    line = result.pv()
    after = games.apply_all(state, line)
    assert len(line) == 2 and after.is_terminal() and after.returns()[0] == 1.0  # the whole turn, two decisions
    mid = result.tree.root.child(line[0])
    assert mid.player == 0 and mid.visits == 1 + sum(mid.child_visits())
    # A single game is worth 1 of max_payoff 3: the normalised value of the win is 1/3.
    assert result.q[result.actions.index(line[0])] == pytest.approx(1 / 3)
    check_visit_invariants(result.tree.root)


@needs_backgammon
def test_backgammon_race_value_before_the_roll_matches_expectiminimax():
    from selfplay.agents import MinimaxAgent

    game = games.make("backgammon")
    # X to roll, checkers on its 6 and 5; O has its 6 and 4: a race of a few rolls, solvable exactly.
    state = game.from_points({6: 1, 5: 1}, {6: 1, 4: 1}, player=0)
    assert state.is_chance()
    exact = MinimaxAgent().value(state)  # payoff units, player 0's view
    result = search(state, RolloutEvaluator(seed=0), MCTSConfig(num_simulations=10000), seed=0)
    # Leaves are scored by random playouts, so the mean converges slowly; 0.1 of a [-3, 3] range.
    # (The sharp chance test is the dice game in tests/mcts/test_search.py.)
    assert abs(result.value * game.max_payoff - exact) < 0.1
    check_visit_invariants(result.tree.root)


@needs_backgammon
def test_stratified_chance_breaks_ties_in_a_random_order_per_node():
    game = games.make("backgammon")
    state = game.from_points({6: 1, 5: 1}, {6: 1, 4: 1}, player=0)  # a roll: 15 non-doubles at 1/18, 6 doubles
    firsts = set()
    for seed in range(12):
        result = search(state, UniformEvaluator(), MCTSConfig(num_simulations=1), seed=seed)
        (outcome,) = [a for a, n in zip(result.actions, result.visits, strict=True) if n]
        assert game.outcome_dice(outcome)[0] != game.outcome_dice(outcome)[1]  # a most likely outcome first
        firsts.add(outcome)
    assert len(firsts) > 3  # not always the outcome the game lists first
