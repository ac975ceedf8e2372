"""Monte-Carlo tree search over any `games.State`: UCT and PUCT, chance nodes, batched leaves.

    from mcts import MCTSConfig, RolloutEvaluator, search
    result = search(state, RolloutEvaluator(seed=0), MCTSConfig(num_simulations=400), seed=0)
    result.select_action(), result.policy(temperature=1.0), result.value, result.pv()

Imports only `games` and numpy (no torch, nothing from training/ or selfplay/).
"""

from mcts.batch import SearchQueue, search_batch
from mcts.config import MCTSConfig
from mcts.debug import render
from mcts.evaluators import Evaluator, RolloutEvaluator, UniformEvaluator, rollout_returns, uniform_priors
from mcts.search import SearchResult, TreeSearch, make_chance, make_select, search, search_many
from mcts.tree import Node, Tree

__all__ = [
    "Evaluator",
    "MCTSConfig",
    "Node",
    "RolloutEvaluator",
    "SearchQueue",
    "SearchResult",
    "Tree",
    "TreeSearch",
    "UniformEvaluator",
    "make_chance",
    "make_select",
    "render",
    "rollout_returns",
    "search",
    "search_batch",
    "search_many",
    "uniform_priors",
]
