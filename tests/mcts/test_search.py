"""MCTS behaviour against ground truth: the minimax oracle, exact expectations, tree invariants."""

import subprocess
import sys

import pytest

import games
from games import apply_all
from mcts import MCTSConfig, RolloutEvaluator, Tree, UniformEvaluator, render, search
from selfplay.agents import AgentSpecError, MinimaxAgent, make_agent
from tests.mcts.testgames import (
    DIE1,
    DiceGame,
    HashEvaluator,
    TwoStepGame,
    alternating_depth_best,
    check_visit_invariants,
)

TTT = games.make("tictactoe")


def ttt(*moves: str) -> games.State:
    """A tic-tac-toe position from cell names, X first."""
    state = TTT.initial_state()
    for m in moves:
        state = state.apply(state.parse_move(m)[0])
    return state


def play(game, agents, seed):
    """One game between agents[0] (player 0) and agents[1]; player 0's return."""
    state = game.initial_state()
    while not state.is_terminal():
        state = state.apply(agents[state.current_player].act(state))
    return state.returns()[0]


# --- tic-tac-toe against the oracle -------------------------------------------------------------


@pytest.mark.parametrize("colour", [0, 1])
def test_uct_2000_sims_never_loses_to_minimax(colour):
    # 20 games with each colour; minimax breaks ties by its seed, so the games differ.
    for g in range(20):
        mcts_agent = make_agent("mcts:sims=2000,c=1.4,reuse=0", TTT, seed=100 + g)
        oracle = make_agent("minimax", TTT, seed=g)
        agents = [mcts_agent, oracle] if colour == 0 else [oracle, mcts_agent]
        result = play(TTT, agents, g)
        mover_result = result if colour == 0 else -result
        assert mover_result >= 0, f"MCTS lost game {g} as player {colour}"


# X to move, X can win at c3 (O threatens c2 too):
#  3 | X | X | . |
#  2 | O | O | . |
#  1 | . | . | . |
#      a   b   c
WIN = ttt("a3", "a2", "b3", "b2")

# O to move and must block at c3:
#  3 | X | X | . |
#  2 | . | O | . |
#  1 | . | . | . |
#      a   b   c
BLOCK = ttt("a3", "b2", "b3")


@pytest.mark.parametrize("selection", ["uct", "puct"])
@pytest.mark.parametrize("position, cell", [(WIN, "c3"), (BLOCK, "c3")])
def test_finds_the_immediate_win_and_blocks_the_immediate_loss(selection, position, cell):
    oracle = MinimaxAgent()
    assert oracle.best_actions(position) == position.parse_move(cell)  # the only right move
    config = MCTSConfig(num_simulations=300, selection=selection)
    result = search(position, RolloutEvaluator(seed=0), config, seed=0)
    assert result.select_action() == position.parse_move(cell)[0]


def test_solver_proves_only_true_values():
    oracle = MinimaxAgent()
    config = MCTSConfig(num_simulations=3000, solver=True)
    result = search(ttt("b2", "a1"), RolloutEvaluator(seed=1), config, seed=1)
    proven = [n for n in result.tree.nodes() if n.proven is not None and not n.state.is_terminal()]
    assert len(proven) > 50
    for node in proven:
        assert node.proven == oracle.value(node.state)
    win = search(WIN, RolloutEvaluator(seed=0), config, seed=0)
    assert win.tree.root.proven == 1.0 and win.value == 1.0
    assert win.proven_best == WIN.parse_move("c3")[0] == win.select_action()


# --- consecutive decisions by one player, chance, payoff scaling --------------------------------


@pytest.mark.parametrize("selection", ["uct", "puct"])
def test_consecutive_decisions_by_one_player_are_read_from_their_view(selection):
    game = TwoStepGame()
    start = game.initial_state()
    oracle = MinimaxAgent()
    assert oracle.best_actions(start) == [0] and alternating_depth_best(start) == 1  # the trap is real
    config = MCTSConfig(num_simulations=400, selection=selection)
    result = search(start, RolloutEvaluator(seed=2), config, seed=2)
    assert result.select_action() == 0
    assert result.pv()[:2] == [0, 0]
    assert result.value > 0.6  # converging to the exact +1
    check_visit_invariants(result.tree.root)


@pytest.mark.parametrize("chance", ["stratified", "sample"])
def test_chance_root_value_converges_to_the_exact_expectation(chance):
    game = DiceGame()
    start = game.initial_state()  # a chance node: player 0 is about to roll
    exact = MinimaxAgent().value(start)  # 0.25 (expectiminimax, payoff units; max_payoff is 2)
    assert abs(exact - 0.25) < 1e-9
    errors = []
    for sims in (2000, 20000):
        config = MCTSConfig(num_simulations=sims, chance=chance)
        result = search(start, RolloutEvaluator(seed=3), config, seed=3)
        errors.append(abs(result.value * game.max_payoff - exact))
        check_visit_invariants(result.tree.root)
    assert errors[1] < 0.05 and errors[1] < errors[0]


def test_a_chance_node_value_is_the_visit_weighted_expectation():
    game = DiceGame()
    # Player 1 rolled a 1 against player 0's 2 and decides: reroll (1) is a chance node over DIE1.
    state = apply_all(game.initial_state(), [2, 0, 1])
    assert state.current_player == 1
    result = search(state, UniformEvaluator(), MCTSConfig(num_simulations=2000), seed=0)
    chance = result.tree.root.child(1)
    exact = sum(p * (face - 2) for face, p in DIE1) / game.max_payoff  # player 1's view: d1 - d0
    assert abs(-chance.value() - exact) < 0.01
    weighted = sum(c.visits * c.value() for c in chance.children) / chance.visits
    assert abs(chance.value() - weighted) < 1e-12
    assert sorted(chance.actions) == [face for face, _ in DIE1]
    for face, p in DIE1:  # stratified: visit shares follow the probabilities
        assert abs(chance.child(face).visits / chance.visits - p) < 0.01, face


def test_search_never_evaluates_chance_or_terminal_nodes():
    game = DiceGame()
    evaluator = HashEvaluator()  # asserts on every state it gets
    for selection in ("uct", "puct"):
        search(game.initial_state(), evaluator, MCTSConfig(num_simulations=500, selection=selection), seed=0)
    assert sum(evaluator.batch_sizes) > 0


# --- tree reuse, noise, reproducibility, results ------------------------------------------------


def test_tree_reuse_after_a_move_keeps_visit_counts():
    config = MCTSConfig(num_simulations=600)
    first = search(ttt("b2"), RolloutEvaluator(seed=0), config, seed=0)
    reply = first.select_action()
    kept = first.tree.root.child(reply)
    before = kept.visits
    child_visits = kept.child_visits()
    subtree = first.tree.advance(reply)
    assert subtree.root is kept and subtree.root.visits == before > 100
    again = search(subtree.state, RolloutEvaluator(seed=1), config, seed=1, tree=subtree)
    assert again.tree.root.visits == before + 600
    assert all(a >= b for a, b in zip(again.tree.root.child_visits(), child_visits, strict=True))
    check_visit_invariants(again.tree.root, fresh=False)
    with pytest.raises(ValueError, match="not rooted"):
        search(ttt("a1"), RolloutEvaluator(seed=1), config, tree=subtree)


def test_tree_reuse_after_a_chance_outcome():
    game = DiceGame()
    start = apply_all(game.initial_state(), [3])  # player 0 rolled a 3 and decides (keep is best)
    first = search(start, RolloutEvaluator(seed=0), MCTSConfig(num_simulations=2000), seed=0)
    # Player 0 keeps; then the game rolls player 1's die: 2.
    after = apply_all(start, [0, 2])
    node = first.tree.root.child(0).child(2)
    found = first.tree.find(after)
    assert found is not None and found.root is node and node.visits > 50
    assert first.tree.advance(0).advance(2).root is node
    again = search(after, RolloutEvaluator(seed=1), MCTSConfig(num_simulations=100), seed=1, tree=found)
    assert again.tree.root.visits == node.visits and node.visits > 150


def test_dirichlet_noise_changes_only_the_root_priors():
    game = games.make("tictactoe")
    start = ttt("b2")
    evaluator = HashEvaluator()
    clean = search(start, evaluator, MCTSConfig(num_simulations=300, selection="puct"), seed=5)
    noisy_config = MCTSConfig(num_simulations=300, selection="puct", dirichlet_epsilon=0.25, dirichlet_alpha=0.3)
    noisy = search(start, evaluator, noisy_config, seed=5)
    assert noisy.tree.root.priors == clean.tree.root.priors  # the evaluator's priors, kept clean
    assert noisy.priors != clean.priors == clean.tree.root.priors
    assert abs(sum(noisy.priors) - 1.0) < 1e-9
    expected_priors, _ = evaluator.evaluate([start])
    for node in noisy.tree.nodes():  # every non-root node carries exactly the evaluator's priors
        if node.player < 0 or node.priors is None:
            continue
        row = evaluator.evaluate([node.state])[0][0][node.actions]
        assert node.priors == pytest.approx((row / row.sum()).tolist(), rel=1e-6)
    assert noisy.visits != clean.visits  # the noise steered the search
    again = search(start, evaluator, noisy_config, seed=5)
    other = search(start, evaluator, noisy_config, seed=6)
    assert again.priors == noisy.priors and other.priors != noisy.priors
    assert game.num_actions == len(expected_priors[0])


@pytest.mark.parametrize("selection", ["uct", "puct"])
def test_reproducible_from_a_seed(selection):
    config = MCTSConfig(num_simulations=500, selection=selection, chance="sample", dirichlet_epsilon=0.25)
    runs = [search(DiceGame().initial_state(), RolloutEvaluator(seed=s), config, seed=s).tree for s in (7, 7, 8)]
    text = [render(t, depth=4, top=9) for t in runs]
    assert text[0] == text[1] and text[0] != text[2]


def test_results_policy_temperature_and_pv():
    result = search(ttt("b2"), RolloutEvaluator(seed=0), MCTSConfig(num_simulations=800), seed=0)
    legal = ttt("b2").legal_actions()
    counts = result.visit_counts()
    assert counts.shape == (9,) and counts[4] == 0 and counts.sum() == 799
    for tau in (1.0, 0.5):
        pi = result.policy(tau)
        assert abs(pi.sum() - 1) < 1e-6 and pi[4] == 0 and set(pi.nonzero()[0]) <= set(legal)
    assert result.policy(0.5).max() > result.policy(1.0).max()
    best = int(counts.argmax())
    assert result.policy(0.0)[best] == 1.0 and result.select_action(0.0) == best
    pv = result.pv()
    assert pv[0] == best and len(pv) >= 2
    state = ttt("b2")
    for a in pv:
        state = state.apply(a)  # the PV is a legal line


def test_zero_temperature_breaks_ties_with_the_seeded_generator():
    import random

    # Uniform evaluator on an empty board: UCT visits the 9 moves nearly equally; make an exact tie.
    result = search(TTT.initial_state(), UniformEvaluator(), MCTSConfig(num_simulations=10), seed=0)
    assert result.visits == [1] * 9
    picks = {result.select_action(0.0, random.Random(s)) for s in range(50)}
    assert len(picks) > 3
    assert result.select_action(0.0, random.Random(1)) == result.select_action(0.0, random.Random(1))


def test_visit_dependent_c_and_fpu_options_run_and_find_the_win():
    for config in (
        MCTSConfig(num_simulations=300, selection="puct", c_base=19652),
        MCTSConfig(num_simulations=300, selection="puct", fpu="parent", fpu_reduction=0.2),
        MCTSConfig(num_simulations=300, selection="uct", fpu="absolute", fpu_value=1.0),
    ):
        result = search(WIN, RolloutEvaluator(seed=0), config, seed=0)
        assert result.select_action() == WIN.parse_move("c3")[0], config
        check_visit_invariants(result.tree.root)


def test_fpu_scores_an_unvisited_child_from_the_parents_value_by_hand():
    from mcts.search import make_select
    from mcts.tree import Node

    # Root visited 5 times, value sum +1.5 (player 0's view: mean +0.3); child 0 visited 4 times, sum +0.4
    # (mean +0.1); the other 8 children unvisited. Priors 0.5, 0.3, then 0.2 / 7 each. PUCT, c = 1:
    # k = sqrt(5) = 2.236; child 0 scores 0.1 + k * 0.5 / 5 = 0.324 for player 0, child 1 (unvisited)
    # FPU + k * 0.3 = FPU + 0.671. For player 1 (sign -1) the means flip: child 0 -0.1 + 0.224 = 0.124.
    root = Node(TTT.initial_state())
    root.visits, root.value_sum = 5, 1.5
    child = Node(TTT.initial_state().apply(0))
    child.visits, child.value_sum = 4, 0.4
    root.children = [child] + [None] * 8
    priors = [0.5, 0.3] + [0.2 / 7] * 7

    def pick(sign: float, **fpu) -> int:
        return make_select(MCTSConfig(selection="puct", c_puct=1.0, **fpu))(root, priors, sign)

    assert pick(+1) == 1  # absolute FPU 0: 0.671 > 0.324
    assert pick(+1, fpu="absolute", fpu_value=-1.0) == 0  # -0.329 < 0.324
    assert pick(+1, fpu="parent", fpu_reduction=0.6) == 1  # 0.3 - 0.6 + 0.671 = 0.371 > 0.324
    assert pick(+1, fpu="parent", fpu_reduction=0.7) == 0  # 0.271 < 0.324
    assert pick(-1, fpu="parent", fpu_reduction=0.2) == 1  # -0.3 - 0.2 + 0.671 = 0.171 > 0.124
    assert pick(-1, fpu="parent", fpu_reduction=0.3) == 0  # 0.071 < 0.124
    assert pick(+1, fpu="inf") == 1  # unvisited first, highest prior first


def test_config_rejects_bad_values():
    for bad in (
        {"num_simulations": 0},
        {"selection": "ucb"},
        {"fpu": "zero"},
        {"chance": "mean"},
        {"dirichlet_epsilon": 2.0},
        {"leaves_per_round": 0},
    ):
        with pytest.raises(ValueError):
            MCTSConfig(**bad)
    with pytest.raises(ValueError, match="unknown MCTS options"):
        MCTSConfig.from_dict({"sims": 3})
    assert MCTSConfig.from_dict({"num_simulations": 3}).num_simulations == 3
    with pytest.raises(ValueError, match="terminal"):
        search(ttt("a1", "b1", "a2", "b2", "a3"), UniformEvaluator())


def test_render_shows_visits_q_and_priors():
    result = search(WIN, RolloutEvaluator(seed=0), MCTSConfig(num_simulations=200), seed=0)
    text = render(result.tree, depth=1)
    first = text.splitlines()[1]
    assert first.split()[0] == "c3" and "N=" in first and "Q=+1.000" in first and "P=0.200" in first
    assert len(render(result.tree, depth=2).splitlines()) > len(text.splitlines())
    assert isinstance(result.tree, Tree)


# --- the agent ---------------------------------------------------------------------------------


def test_mcts_agent_spec_act_and_evaluate():
    agent = make_agent("mcts:sims=400,c=1.4", TTT, seed=0)
    assert agent.act(BLOCK) == BLOCK.parse_move("c3")[0]
    info = agent.evaluate(WIN)
    assert info.top[0][0] == WIN.parse_move("c3")[0] and info.value > 0.5
    assert info.top[0][1] >= info.top[1][1]
    dice = make_agent("mcts:sims=3000,rollouts=2", DiceGame(), seed=0)
    start = apply_all(DiceGame().initial_state(), [3])  # player 0 rolled a 3: keep is worth +1.2
    info = dice.evaluate(start)
    assert info.top[0][0] == 0 and abs(info.value - 1.2) < 0.15  # payoff units (max_payoff = 2)
    with pytest.raises(AgentSpecError, match="no option"):
        make_agent("mcts:depth=3", TTT)
    with pytest.raises(AgentSpecError, match=r"option sims='0' must be >= 1"):  # the option typed (issue 43)
        make_agent("mcts:sims=0", TTT)


def test_agent_reuses_its_tree_between_moves():
    agent = make_agent("mcts:sims=300", TTT, seed=0)
    start = TTT.initial_state()
    a = agent.act(start)
    reply = [x for x in start.apply(a).legal_actions()][0]
    state = start.apply(a).apply(reply)
    kept = agent.tree.root.child(a).child(reply)
    visits = kept.visits if kept is not None else 0
    agent.act(state)
    assert agent.tree.root.visits == visits + 300


def test_mcts_imports_neither_torch_nor_selfplay():
    code = "import sys, mcts; bad = [m for m in ('torch', 'selfplay', 'training') if m in sys.modules]; print(bad)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


class OnePriorEvaluator:
    """Value 0 everywhere; prior 0.9 on the lowest legal action, the rest shared."""

    def evaluate(self, states):
        import numpy as np

        priors = np.zeros((len(states), states[0].game.num_actions), dtype=np.float32)
        for i, s in enumerate(states):
            legal = s.legal_actions()
            priors[i, legal] = 0.1 / (len(legal) - 1) if len(legal) > 1 else 1.0
            priors[i, legal[0]] = 0.9 if len(legal) > 1 else 1.0
        return priors, np.zeros(len(states))


def test_puct_follows_the_priors_and_uct_ignores_them():
    start = TTT.initial_state()
    config = MCTSConfig(num_simulations=200, selection="puct")
    puct = search(start, OnePriorEvaluator(), config, seed=0)
    assert puct.priors[0] == pytest.approx(0.9) and puct.visits[0] > 0.5 * sum(puct.visits)
    uct = search(start, OnePriorEvaluator(), MCTSConfig(num_simulations=200, selection="uct"), seed=0)
    assert uct.visits[0] < 0.3 * sum(uct.visits)
