"""search_batch and SearchQueue: one evaluator call per round, results equal to sequential search, virtual loss."""

import pytest

import games
from games import apply_all
from mcts import MCTSConfig, SearchQueue, UniformEvaluator, render, search, search_batch
from tests.mcts.testgames import DiceGame, HashEvaluator, check_visit_invariants


def positions():
    """Tic-tac-toe positions a few random moves in, for a batch."""
    import random

    game = games.make("tictactoe")
    out = []
    for seed in range(6):
        rng = random.Random(seed)
        s = game.initial_state()
        for _ in range(seed % 4):
            s = s.apply(rng.choice(s.legal_actions()))
        out.append(s)
    return out


def same_trees(a, b):
    return render(a.tree, depth=9, top=9) == render(b.tree, depth=9, top=9)


@pytest.mark.parametrize(
    "config",
    [
        MCTSConfig(num_simulations=150, selection="puct", dirichlet_epsilon=0.25, dirichlet_alpha=0.5),
        MCTSConfig(num_simulations=150, selection="puct", c_base=50.0, fpu="parent", fpu_reduction=0.1),
        MCTSConfig(num_simulations=150, selection="uct", solver=True),
    ],
)
def test_batched_equals_sequential_with_the_same_seeds(config):
    states = positions()
    seeds = [11 * i + 1 for i in range(len(states))]
    batched = search_batch(states, HashEvaluator(), config, seeds=seeds)
    for state, seed, b in zip(states, seeds, batched, strict=True):
        s = search(state, HashEvaluator(), config, seed=seed)
        assert b.visits == s.visits and b.value == s.value and b.priors == s.priors
        assert same_trees(b, s)


def test_batched_equals_sequential_through_chance_nodes():
    game = DiceGame()
    states = [game.initial_state(), apply_all(game.initial_state(), [1]), apply_all(game.initial_state(), [3, 0, 2])]
    config = MCTSConfig(num_simulations=300, selection="puct", chance="sample")
    batched = search_batch(states, HashEvaluator(), config, seeds=[1, 2, 3])
    for state, seed, b in zip(states, [1, 2, 3], batched, strict=True):
        assert same_trees(b, search(state, HashEvaluator(), config, seed=seed))


def test_one_evaluator_call_per_round_across_trees():
    states = [games.make("tictactoe").initial_state()] * 8
    evaluator = HashEvaluator()
    results = search_batch(states, evaluator, MCTSConfig(num_simulations=50, selection="puct"), seeds=range(8))
    assert len(evaluator.batch_sizes) <= 50  # one call per round at most
    assert evaluator.batch_sizes[0] == 8  # every tree's root in the first call
    assert max(evaluator.batch_sizes) == 8
    assert all(r.tree.root.visits == 50 and r.simulations == 50 for r in results)


@pytest.mark.parametrize("leaves", [4, 16])
def test_virtual_loss_spreads_leaves_and_leaves_no_trace(leaves):
    states = positions()
    evaluator = HashEvaluator()
    config = MCTSConfig(num_simulations=200, selection="puct", leaves_per_round=leaves)
    results = search_batch(states, evaluator, config, seeds=range(len(states)))
    # Fewer evaluator calls than simulations: several leaves per tree per round.
    assert len(evaluator.batch_sizes) < 200 // 2
    for r in results:
        assert r.simulations == 200 and r.tree.root.visits == 200
        check_visit_invariants(r.tree.root)  # virtual visits all taken back
        for node in r.tree.nodes():
            if node.player >= 0 and node.children:
                # values are back to real backups: |mean| <= 1
                assert abs(node.value()) <= 1.0 + 1e-9


class KeyRecorder(HashEvaluator):
    """HashEvaluator that also records the keys of each batch."""

    def __init__(self):
        super().__init__()
        self.keys = []

    def evaluate(self, states):
        self.keys.append([id(s) for s in states])  # one state object per node
        return super().evaluate(states)


def test_virtual_loss_gives_one_tree_several_distinct_leaves_per_call():
    evaluator = KeyRecorder()
    config = MCTSConfig(num_simulations=300, selection="puct", leaves_per_round=8)
    (result,) = search_batch([games.make("tictactoe").initial_state()], evaluator, config, seeds=[0])
    assert max(len(k) for k in evaluator.keys) == 8  # without virtual loss every descent would meet the same leaf
    assert all(len(set(k)) == len(k) for k in evaluator.keys)  # distinct leaves within a call
    assert result.simulations == 300 and sum(result.visits) == 299


def test_batch_argument_checks_and_tree_reuse():
    states = positions()[:2]
    with pytest.raises(ValueError, match="seeds"):
        search_batch(states, HashEvaluator(), MCTSConfig(num_simulations=5), seeds=[1])
    first = search_batch(states, HashEvaluator(), MCTSConfig(num_simulations=40), seeds=[1, 2])
    again = search_batch(states, HashEvaluator(), MCTSConfig(num_simulations=10), trees=[r.tree for r in first])
    assert [r.tree.root.visits for r in again] == [50, 50]


def test_batched_uct_with_a_values_only_evaluator_equals_sequential():
    # UniformEvaluator offers values(); UCT then skips priors, in search_batch as in search.
    states = positions()
    config = MCTSConfig(num_simulations=120, selection="uct", fpu="parent", fpu_reduction=0.05)
    batched = search_batch(states, UniformEvaluator(), config, seeds=range(len(states)))
    for i, (state, b) in enumerate(zip(states, batched, strict=True)):
        assert same_trees(b, search(state, UniformEvaluator(), config, seed=i))


def test_trees_with_their_own_configs_each_equal_their_sequential_search():
    states = positions()
    full = MCTSConfig(num_simulations=120, selection="puct", dirichlet_epsilon=0.25, dirichlet_alpha=0.5)
    fast = MCTSConfig(num_simulations=15, selection="puct")
    configs = [full if i % 3 == 0 else fast for i in range(len(states))]
    evaluator = HashEvaluator()
    batched = search_batch(states, evaluator, configs, seeds=range(len(states)))
    for state, config, seed, b in zip(states, configs, range(len(states)), batched, strict=True):
        s = search(state, HashEvaluator(), config, seed=seed)
        assert b.simulations == config.num_simulations and same_trees(b, s)
    # every tree in the first 15 rounds' calls, then only the two full searches
    assert evaluator.batch_sizes[0] == len(states) and evaluator.batch_sizes[-1] <= 2
    with pytest.raises(ValueError, match="selection"):
        search_batch(states[:2], HashEvaluator(), [full, MCTSConfig(num_simulations=5, selection="uct")])


def test_queue_searches_started_in_later_rounds_equal_their_sequential_search():
    states = positions()
    config = MCTSConfig(num_simulations=40, selection="puct", c_base=50.0, fpu="parent", fpu_reduction=0.1)
    evaluator = HashEvaluator()
    queue = SearchQueue(evaluator)
    finished: dict[int, object] = {}
    queue.start(0, states[0], config, seed=0)
    rounds = 0
    while queue or len(finished) < len(states):
        if rounds % 5 == 0 and 0 < rounds // 5 < len(states):  # a new search every 5 rounds, while others run
            queue.start(rounds // 5, states[rounds // 5], config, seed=rounds // 5)
        for key, result in queue.step():
            finished[key] = result
        rounds += 1
        assert rounds < 1000
    for k, state in enumerate(states):
        assert same_trees(finished[k], search(state, HashEvaluator(), config, seed=k))
    # while several searches overlapped, their leaves shared calls
    assert max(evaluator.batch_sizes) > 1 and sum(evaluator.batch_sizes) <= 40 * len(states)
    with pytest.raises(ValueError, match="still running"):
        queue.start(1, states[1], config)
        queue.start(1, states[1], config)
