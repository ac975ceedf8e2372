"""Many searches, one evaluator call per round across all their trees: `search_batch` and `SearchQueue`.

Each round every running search descends to one new leaf (with `config.leaves_per_round` > 1, up
to that many, spread by virtual loss); all the leaves go to the evaluator together, then each tree
expands its leaves and backs up. A tree's operations are those of `mcts.search` in the same order,
so with `leaves_per_round = 1` the results equal searching the trees one by one with the same seeds,
provided the evaluator is a function of the states (a network in eval mode; not `RolloutEvaluator`,
whose one generator is consumed in a different order when the trees interleave).

`search_batch` starts its searches together and returns when the last one ends. `SearchQueue`
lets searches start and end at different rounds (each with its own config): self-play starts a
game's next search the round its last one ended, so the evaluator's batches stay as large as the
number of games in progress, however their simulation counts differ.
"""

from __future__ import annotations

import random
from collections.abc import Hashable, Sequence

from games import State
from mcts.config import MCTSConfig
from mcts.evaluators import Evaluator
from mcts.search import SearchResult, TreeSearch, value_fn
from mcts.tree import Node, Tree


def _apply_virtual_loss(path: list[Node], amount: int) -> None:
    """Add `amount` visits along `path`, each a loss for the player who chose the edge (undo with -amount)."""
    path[0].visits += amount
    for parent, node in zip(path, path[1:], strict=False):
        node.visits += amount
        if parent.player == 0:
            node.value_sum -= amount
        elif parent.player == 1:
            node.value_sum += amount


class _Running:
    """One search in a queue: its tree search, simulations left, leaves per round and virtual loss."""

    __slots__ = ("search", "remaining", "per_round", "vloss")

    def __init__(self, search: TreeSearch, config: MCTSConfig):
        self.search = search
        self.remaining = config.num_simulations
        self.per_round = config.leaves_per_round
        self.vloss = config.virtual_loss if config.leaves_per_round > 1 else 0


class SearchQueue:
    """Searches that start and end at different rounds, their leaves evaluated together each round.

        queue = SearchQueue(evaluator)
        queue.start(key, state, config, seed, tree)   # any time; keys are the caller's (unique while running)
        for key, result in queue.step(): ...          # one round: the searches that ended in it
    All configs must share one selection rule (UCT searches can skip priors only all together).
    """

    def __init__(self, evaluator: Evaluator):
        self.evaluator = evaluator
        self.running: dict[Hashable, _Running] = {}
        self.selection: str | None = None
        self.values_only = None

    def __len__(self) -> int:
        return len(self.running)

    def start(
        self, key: Hashable, state: State, config: MCTSConfig, seed: int | None = None, tree: Tree | None = None
    ) -> None:
        """Begin searching `state` (reusing `tree` if given) under `key`."""
        if key in self.running:
            raise ValueError(f"SearchQueue: a search under key {key!r} is still running")
        if self.selection is None:
            self.selection = config.selection
            self.values_only = value_fn(self.evaluator, config)
        elif config.selection != self.selection:
            raise ValueError(
                f"SearchQueue: every search must use one selection rule ({self.selection}), got {config.selection}"
            )
        self.running[key] = _Running(TreeSearch(state, config, random.Random(seed), tree), config)

    def step(self) -> list[tuple[Hashable, SearchResult]]:
        """One round: a leaf (or up to leaves_per_round) from every running search, one evaluator call.

        Returns the searches that finished in this round, in the order they were started.
        """
        leaves: list[tuple[_Running, Node, list[Node]]] = []
        for run in self.running.values():
            pending: set[int] = set()
            for _ in range(run.per_round):
                if run.remaining == 0:
                    break
                found = run.search.descend()
                if found is None:  # ended at a terminal or proven node, already backed up
                    run.remaining -= 1
                    continue
                leaf, path = found
                if id(leaf) in pending:  # virtual loss could not steer away from a waiting leaf
                    break
                pending.add(id(leaf))
                if run.vloss:
                    _apply_virtual_loss(path, run.vloss)
                leaves.append((run, leaf, path))
                run.remaining -= 1
        if leaves:
            batch = [leaf.state for _, leaf, _ in leaves]
            if self.values_only is not None:
                priors, values = None, self.values_only(batch)
            else:
                priors, values_array = self.evaluator.evaluate(batch)  # [N, A] rows: expand takes the legal ones
                values = values_array.tolist()  # [N]: Python floats
            for j, (run, leaf, path) in enumerate(leaves):
                if run.vloss:
                    _apply_virtual_loss(path, -run.vloss)
                run.search.expand(leaf, path, None if priors is None else priors[j], float(values[j]))
        done = [key for key, run in self.running.items() if run.remaining == 0]
        return [(key, self.running.pop(key).search.result()) for key in done]


def search_batch(
    states: Sequence[State],
    evaluator: Evaluator,
    config: MCTSConfig | Sequence[MCTSConfig] | None = None,
    seeds: Sequence[int | None] | None = None,
    trees: Sequence[Tree | None] | None = None,
) -> list[SearchResult]:
    """Search every state together; `seeds[i]` and `trees[i]` mean what `search`'s `seed` and `tree` do.

    `config` is one config for every tree or one per tree (all with the same `selection`).
    """
    n = len(states)
    if config is None or isinstance(config, MCTSConfig):
        configs = [config or MCTSConfig()] * n
    else:
        configs = list(config)
    seeds = list(seeds) if seeds is not None else [None] * n
    trees = list(trees) if trees is not None else [None] * n
    if len(seeds) != n or len(trees) != n or len(configs) != n:
        raise ValueError(
            f"search_batch: {n} states but {len(seeds)} seeds, {len(trees)} trees and {len(configs)} configs"
        )
    queue = SearchQueue(evaluator)
    for i, (state, c, seed, tree) in enumerate(zip(states, configs, seeds, trees, strict=True)):
        queue.start(i, state, c, seed, tree)
    results: list[SearchResult | None] = [None] * n
    while queue:
        for i, result in queue.step():
            results[i] = result  # type: ignore[index]
    return results  # type: ignore[return-value]
