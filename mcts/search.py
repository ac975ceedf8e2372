"""MCTS over any `games.State`: UCT or PUCT selection, chance nodes, solver, results.

A simulation descends from the root by the selection rule (chance nodes: by `config.chance`) to a
node no simulation has reached, creating it. A new decision node is the leaf: the evaluator scores
it once (priors over its legal actions, a value from its mover's view), it is expanded, and the value
is backed up along the path. A new chance node is never evaluated; the descent passes through it.
A terminal (or, with the solver, proven) node ends the simulation with its exact value.

Values are summed from player 0's view and read from the view of the player who chooses at each
node, never by alternating depth. `TreeSearch` holds one tree's search; `search` runs it with one
evaluator call per simulation, `mcts.batch.search_batch` runs many with one call per round.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from games import CHANCE, State
from mcts import gumbel
from mcts.config import MCTSConfig
from mcts.evaluators import Evaluator
from mcts.tree import Node, Tree

SelectFn = Callable[[Node, list[float], float], int]
"""(node, priors [K], sign: +1 if player 0 chooses, -1 if player 1) -> index of the child to descend to."""

ChanceFn = Callable[[Node], int]
"""(chance node) -> index of the outcome to descend to."""

_INF = float("inf")


def _uct_score(ch: Node, sgn: float, k: float, solver: bool) -> float:
    """A visited child's UCT score (its exact value, no bonus, when proven and the solver is on)."""
    if solver and ch.proven is not None:
        return sgn * ch.proven
    return sgn * ch.value_sum / ch.visits + k / math.sqrt(ch.visits)


def make_select(config: MCTSConfig) -> SelectFn:
    """The decision-node selection rule for `config` (UCT or PUCT, its FPU, solver-aware or not)."""
    solver = config.solver
    fpu_mode = config.fpu_mode
    fpu_value = config.fpu_value
    fpu_reduction = config.fpu_reduction
    sqrt, log = math.sqrt, math.log

    if config.selection == "uct":
        c = config.c_uct

        def uct(node: Node, priors: list[float], sgn: float) -> int:
            children = node.children
            k = c * sqrt(log(node.visits))
            if None in children:  # type: ignore[operator]
                if fpu_mode == "inf":
                    return children.index(None)  # type: ignore[union-attr]
                fpu = fpu_value if fpu_mode == "absolute" else sgn * node.value_sum / node.visits - fpu_reduction
                scores = [fpu if ch is None else _uct_score(ch, sgn, k, solver) for ch in children]  # type: ignore[union-attr]
            elif solver:
                scores = [_uct_score(ch, sgn, k, True) for ch in children]  # type: ignore[arg-type, union-attr]
            elif sgn > 0:
                scores = [ch.value_sum / ch.visits + k / sqrt(ch.visits) for ch in children]  # type: ignore[union-attr]
            else:
                scores = [k / sqrt(ch.visits) - ch.value_sum / ch.visits for ch in children]  # type: ignore[union-attr]
            return scores.index(max(scores))

        return uct

    c_puct = config.c_puct
    c_base = config.c_base

    def puct(node: Node, priors: list[float], sgn: float) -> int:
        children = node.children
        big_n = node.visits
        cs = c_puct if c_base is None else c_puct + log((1.0 + big_n + c_base) / c_base)
        k = cs * sqrt(big_n)
        if fpu_mode == "inf":
            fpu = 1e9  # unvisited first, highest prior first
        elif fpu_mode == "absolute":
            fpu = fpu_value
        else:
            fpu = sgn * node.value_sum / big_n - fpu_reduction
        # One pass keeping the first best (a loop beats a list, max and index here: this runs every step).
        best, best_i = -math.inf, 0
        for i, ch in enumerate(children):  # type: ignore[arg-type]
            if ch is None:
                score = fpu + k * priors[i]
            elif solver and ch.proven is not None:
                score = sgn * ch.proven
            else:
                n = ch.visits
                score = sgn * ch.value_sum / n + k * priors[i] / (1 + n)
            if score > best:
                best, best_i = score, i
        return best_i

    return puct


def make_chance(config: MCTSConfig, rng: random.Random) -> ChanceFn:
    """The chance-node rule: stratified (largest prob / (visits + 1)) or sampled by probability."""
    if config.chance == "stratified":

        def stratified(node: Node) -> int:
            best, best_i, i = -1.0, 0, 0
            for p, ch in zip(node.priors, node.children, strict=True):  # type: ignore[arg-type]
                s = p if ch is None else p / (ch.visits + 1)
                if s > best:
                    best, best_i = s, i
                i += 1
            return best_i

        return stratified

    def sample(node: Node) -> int:
        r = rng.random()
        acc = 0.0
        priors = node.priors
        for i, p in enumerate(priors):  # type: ignore[arg-type]
            acc += p
            if r < acc:
                return i
        return len(priors) - 1  # type: ignore[arg-type]

    return sample


@dataclass
class SearchResult:
    """What one search found at its root."""

    tree: Tree
    actions: list[int]  # [K] root actions (chance outcomes at a chance root)
    visits: list[int]  # [K] root child visits
    q: list[float]  # [K] child mean values, mover's view, normalised; nan where unvisited
    priors: list[float]  # [K] the root priors the search used (noise mixed in)
    value: float  # root mean value, mover's view (player 0's at a chance root), normalised to [-1, 1]
    num_actions: int  # game.num_actions
    simulations: int  # simulations this search ran
    rng: random.Random = field(repr=False)  # the search's generator, for seeded action selection
    proven_best: int | None = None  # solver: a root action proven to achieve the root's proven value
    gumbel_action: int | None = None  # root_selection='gumbel': the action the search chose
    improved: list[float] | None = None  # root_selection='gumbel': [K] softmax(logit + σ(completed q))
    pruned: list[float] | None = None  # forced_playouts > 0: [K] visits with the forced ones pruned back

    def policy_target(self) -> np.ndarray:
        """[A] float32 training target: the Gumbel improved policy, the pruned visits with forced playouts,
        else the visit distribution."""
        weights = self.improved if self.improved is not None else self.pruned
        if weights is None:
            return self.policy(1.0)
        w = np.asarray(weights, dtype=np.float64)
        out = np.zeros(self.num_actions, dtype=np.float32)
        out[self.actions] = w / w.sum()
        return out

    def visit_counts(self) -> np.ndarray:
        """[A] float32 root visits per action id (0 for illegal actions)."""
        out = np.zeros(self.num_actions, dtype=np.float32)
        out[self.actions] = self.visits
        return out

    def policy(self, temperature: float = 1.0) -> np.ndarray:
        """[A] float32 visits^(1/τ) normalised over the legal actions; τ = 0 spreads over the most visited."""
        visits = np.asarray(self.visits, dtype=np.float64)  # [K]
        if temperature <= 0 or visits.max() <= 0:
            w = (visits == visits.max()).astype(np.float64)
        else:
            w = (visits / visits.max()) ** (1.0 / temperature)
        out = np.zeros(self.num_actions, dtype=np.float32)
        out[self.actions] = w / w.sum()
        return out

    def select_action(self, temperature: float = 0.0, rng: random.Random | None = None) -> int:
        """An action by visits^(1/τ); τ = 0: a proven-best action, else the most visited (seeded tie-break).

        A Gumbel search's own choice wins at any τ (its noise is the exploration)."""
        if self.gumbel_action is not None:
            return self.gumbel_action
        rng = rng or self.rng
        top = max(self.visits)
        if temperature <= 0 and self.proven_best is not None:
            return self.proven_best
        if temperature <= 0 or top == 0:
            return rng.choice([a for a, v in zip(self.actions, self.visits, strict=True) if v == top])
        weights = [(v / top) ** (1.0 / temperature) for v in self.visits]
        return rng.choices(self.actions, weights)[0]

    def pv(self) -> list[int]:
        """The principal variation: actions along the most-visited children (stops at chance nodes)."""
        return self.tree.principal_variation()

    def top(self, k: int = 5) -> list[tuple[int, int, float]]:
        """The `k` most visited root actions as (action, visits, q), best first."""
        order = sorted(range(len(self.actions)), key=lambda i: (-self.visits[i], self.actions[i]))
        return [(self.actions[i], self.visits[i], self.q[i]) for i in order[:k]]


class TreeSearch:
    """One tree's search state: `descend` to a leaf, `expand` it with its evaluation, read `result`."""

    def __init__(self, state: State, config: MCTSConfig, rng: random.Random, tree: Tree | None = None):
        if state.is_terminal():
            raise ValueError("cannot search a terminal state")
        if tree is None:
            tree = Tree.fresh(state)
        elif tree.root.state.key() != state.key():
            raise ValueError("the tree given for reuse is not rooted at the state searched")
        self.tree = tree
        self.config = config
        self.rng = rng
        self.select = make_select(config)
        self.choose_outcome = make_chance(config, rng)
        self.use_priors = config.selection == "puct"
        self.solver = config.solver
        self.simulations = 0
        self.root_priors: list[float] | None = None
        self.gumbel = config.root_selection == "gumbel"
        self.forced = config.forced_playouts > 0 and config.selection == "puct" and not self.gumbel
        self.root_raw_value: float | None = None  # the evaluator's value of the root (mover's view)
        self.shuffle_outcomes = config.chance == "stratified"
        if tree.root.player == CHANCE and tree.root.visits == 0 and self.shuffle_outcomes:
            self._shuffle_outcomes(tree.root)
        if tree.root.expanded:
            self._prepare_root()

    def _shuffle_outcomes(self, node: Node) -> None:
        """Put a new chance node's outcomes in a random order: stratified selection breaks ties by it."""
        order = list(range(len(node.actions)))  # type: ignore[arg-type]
        self.rng.shuffle(order)
        node.actions = [node.actions[i] for i in order]  # type: ignore[index]
        node.priors = [node.priors[i] for i in order]  # type: ignore[index]

    def _prepare_root(self) -> None:
        """Fix the root priors for this search: Dirichlet noise drawn once, if configured."""
        root = self.tree.root
        priors = root.priors
        eps = self.config.dirichlet_epsilon
        if self.gumbel and root.player >= 0:
            self._prepare_gumbel(root)
            priors = root.priors
        elif root.player >= 0 and eps > 0:
            alpha = self.config.dirichlet_alpha
            noise = [self.rng.gammavariate(alpha, 1.0) for _ in priors]  # type: ignore[union-attr]
            total = sum(noise) or 1.0
            priors = [(1 - eps) * p + eps * x / total for p, x in zip(priors, noise, strict=True)]  # type: ignore[arg-type]
        self.root_priors = priors
        self.tree.root_priors = priors

    def _prepare_gumbel(self, root: Node) -> None:
        """Draw the root's Gumbel noise, pick the m considered actions, and lay out sequential halving."""
        k = len(root.priors)  # type: ignore[arg-type]
        self._logits = gumbel.logits_of(root.priors)  # type: ignore[arg-type]
        self._noise = gumbel.gumbel_noise(k, self.rng) if self.config.gumbel_noise else [0.0] * k
        m = min(self.config.gumbel_k, k)
        ranked = sorted(range(k), key=lambda i: -(self._noise[i] + self._logits[i]))
        self._considered = ranked[:m]
        self._base = [0 if c is None else c.visits for c in root.children]  # type: ignore[union-attr]
        descents = self.config.num_simulations - (1 if root.visits == 0 else 0)  # a new root's evaluation is one
        self._schedule = gumbel.considered_visits(m, max(descents, 1))
        self._root_descents = 0

    def _root_stats(self) -> tuple[list[int], list[float]]:
        """(visits this search, q in the mover's view with v_mix completing the unvisited) per root action."""
        root = self.tree.root
        sgn = -1.0 if root.player == 1 else 1.0
        children = root.children  # type: ignore[union-attr]
        visits = [0 if c is None else c.visits - b for c, b in zip(children, self._base, strict=True)]  # type: ignore[union-attr]
        q = [0.0 if c is None or c.visits == 0 else sgn * c.value_sum / c.visits for c in children]  # type: ignore[union-attr]
        raw = self.root_raw_value if self.root_raw_value is not None else sgn * root.value()
        return visits, gumbel.completed_q(raw, root.priors, q, visits)  # type: ignore[arg-type]

    def _gumbel_scores(self) -> tuple[list[int], list[float]]:
        """(visits, g + logit + σ(completed q)) per root action."""
        visits, completed = self._root_stats()
        sig = gumbel.sigma(completed, visits, self.config.c_visit, self.config.c_scale)
        return visits, [g + lg + s for g, lg, s in zip(self._noise, self._logits, sig, strict=True)]

    def _gumbel_pick(self) -> int:
        """The root child of the next simulation: a considered action at the schedule's visit count, best score."""
        visits, scores = self._gumbel_scores()
        j = min(self._root_descents, len(self._schedule) - 1)
        self._root_descents += 1
        due = [i for i in self._considered if visits[i] == self._schedule[j]]
        if not due:  # off the schedule (a reused tree, a pending leaf): the least visited considered action
            least = min(visits[i] for i in self._considered)
            due = [i for i in self._considered if visits[i] == least]
        return max(due, key=lambda i: scores[i])

    def _forced_child(self) -> int | None:
        """The root child most short of its forced playouts sqrt(k · P · N), or None if none is short."""
        root = self.tree.root
        children = root.children  # type: ignore[union-attr]
        total = sum(0 if c is None else c.visits for c in children)  # type: ignore[union-attr]
        k = self.config.forced_playouts
        best, best_gap = None, 0.0
        for i, (c, p) in enumerate(zip(children, self.root_priors, strict=True)):  # type: ignore[arg-type]
            gap = math.sqrt(k * p * total) - (0 if c is None else c.visits)
            if gap > best_gap and (c is None or c.proven is None):
                best, best_gap = i, gap
        return best

    def descend(self) -> tuple[Node, list[Node]] | None:
        """Select to a new decision node and return (leaf, path); None if the simulation already ended."""
        root = self.tree.root
        node = root
        path = [node]
        select = self.select
        while True:
            children = node.children
            if children is None:
                return node, path
            player = node.player
            if player >= 0 and node is root and self.gumbel:
                i = self._gumbel_pick()
            elif player >= 0 and node is root and self.forced and (forced := self._forced_child()) is not None:
                i = forced
            elif player >= 0:
                i = select(node, self.root_priors if node is root else node.priors, -1.0 if player == 1 else 1.0)  # type: ignore[arg-type]
            else:
                i = self.choose_outcome(node)
            child = children[i]
            if child is None:
                child = Node(node.state.apply(node.actions[i]))  # type: ignore[index]
                children[i] = child
                path.append(child)
                if child.children is None:
                    return child, path
                if child.player == CHANCE and self.shuffle_outcomes:
                    self._shuffle_outcomes(child)
            else:
                path.append(child)
            if child.proven is not None:
                self.backup(path, child.proven)
                if self.solver:
                    self._prove(path)
                return None
            node = child

    def expand(self, leaf: Node, path: list[Node], priors: Sequence[float] | np.ndarray | None, value: float) -> None:
        """Give `leaf` children and priors ([A] evaluator row, a list or array; None: uniform); back up `value` (mover's view)."""
        actions = leaf.state.legal_actions()
        k = len(actions)
        if self.use_priors and priors is not None:
            p = priors[actions].tolist() if isinstance(priors, np.ndarray) else [priors[a] for a in actions]
            total = sum(p)
            p = [x / total for x in p] if total > 0 else [1.0 / k] * k
        else:
            p = [1.0 / k] * k
        leaf.actions = actions
        leaf.priors = p
        leaf.children = [None] * k
        if leaf is self.tree.root:
            self.root_raw_value = value
            self._prepare_root()
        self.backup(path, value if leaf.player == 0 else -value)

    def backup(self, path: list[Node], value0: float) -> None:
        """Add one visit and `value0` (player 0's view) to every node on the path."""
        self.simulations += 1
        for node in path:
            node.visits += 1
            node.value_sum += value0

    def _prove(self, path: list[Node]) -> None:
        """Solver: mark ancestors of a proven node proven while their children allow it."""
        for node in reversed(path[:-1]):
            if node.proven is not None or not _try_prove(node):
                return

    def result(self) -> SearchResult:
        """The root's statistics as a SearchResult."""
        root = self.tree.root
        sgn = -1.0 if root.player == 1 else 1.0
        visits = root.child_visits()
        q = [
            math.nan if c is None or c.visits == 0 else sgn * c.value()
            for c in root.children  # type: ignore[union-attr]
        ]
        proven_best = None
        if root.proven is not None and root.player >= 0:
            proven = [
                (c.visits, a)
                for a, c in zip(root.actions, root.children, strict=True)  # type: ignore[arg-type]
                if c is not None and c.proven == root.proven
            ]
            proven_best = max(proven)[1] if proven else None
        gumbel_action = improved = None
        if self.gumbel and root.player >= 0 and root.children is not None:
            visits_now, completed = self._root_stats()
            sig = gumbel.sigma(completed, visits_now, self.config.c_visit, self.config.c_scale)
            improved = gumbel.improved_policy(self._logits, sig)
            top = max(visits_now[i] for i in self._considered)
            survivors = [i for i in self._considered if visits_now[i] == top]
            best = max(survivors, key=lambda i: self._noise[i] + self._logits[i] + sig[i])
            gumbel_action = root.actions[best]  # type: ignore[index]
        pruned = None
        if self.forced and root.player >= 0 and root.children is not None:
            q_now = [0.0 if c is None or c.visits == 0 else sgn * c.value() for c in root.children]
            pruned = prune_forced(visits, q_now, self.root_priors, self.config.c_puct, self.config.forced_playouts)  # type: ignore[arg-type]
        return SearchResult(
            pruned=pruned,
            gumbel_action=gumbel_action,
            improved=improved,
            tree=self.tree,
            actions=list(root.actions),  # type: ignore[arg-type]
            visits=visits,
            q=q,
            priors=list(self.root_priors if self.root_priors is not None else root.priors),  # type: ignore[arg-type]
            value=sgn * root.value(),
            num_actions=root.state.game.num_actions,
            simulations=self.simulations,
            rng=self.rng,
            proven_best=proven_best,
        )


def prune_forced(
    visits: Sequence[int], q: Sequence[float], priors: Sequence[float], c_puct: float, k: float
) -> list[float]:
    """KataGo's policy target pruning: each child but the most visited loses up to its sqrt(k · P · N) forced
    playouts, as long as its PUCT score stays below the best child's; children left with one visit or less go.

    PUCT(c, n) = Q(c) + c_puct · P(c) · sqrt(N) / (1 + n), N the root children's total visits (real-valued n).
    """
    total = sum(visits)
    if total == 0:
        return [float(v) for v in visits]
    root_n = math.sqrt(total)
    best = max(range(len(visits)), key=lambda i: visits[i])
    best_score = q[best] + c_puct * priors[best] * root_n / (1 + visits[best])
    out = []
    for i, (n, qi, p) in enumerate(zip(visits, q, priors, strict=True)):
        if i == best or n == 0:
            out.append(float(n))
            continue
        floor = n - math.sqrt(k * p * total)
        gap = best_score - qi
        # the fewest visits that keep PUCT(c) < PUCT(c*): c_puct · p · sqrt(N) / (1 + n') < gap
        keep = c_puct * p * root_n / gap - 1.0 if gap > 0 else float(n)
        kept = min(float(n), max(floor, keep))
        out.append(0.0 if kept <= 1.0 else kept)
    return out


def _try_prove(node: Node) -> bool:
    """Set `node.proven` if its children prove it; whether they did."""
    children = node.children
    if not children:
        return False
    if node.player == CHANCE:
        if any(c is None or c.proven is None for c in children):
            return False
        node.proven = sum(p * c.proven for p, c in zip(node.priors, children, strict=True))  # type: ignore[arg-type, misc, union-attr]
        return True
    sgn = -1.0 if node.player == 1 else 1.0
    best: float | None = None
    all_proven = True
    for c in children:
        if c is None or c.proven is None:
            all_proven = False
            continue
        v = sgn * c.proven
        if best is None or v > best:
            best = v
    if best is not None and (all_proven or best >= 1.0 - 1e-12):
        node.proven = sgn * best
        return True
    return False


def value_fn(evaluator: Evaluator, config: MCTSConfig) -> Callable[[Sequence[State]], list[float]] | None:
    """The evaluator's `values` method when the search can skip priors (UCT) and it has one, else None."""
    if config.selection == "uct":
        return getattr(evaluator, "values", None)
    return None


def search(
    state: State,
    evaluator: Evaluator,
    config: MCTSConfig | None = None,
    seed: int | None = None,
    tree: Tree | None = None,
) -> SearchResult:
    """Run `config.num_simulations` simulations from `state` (reusing `tree` if given) and report the root."""
    config = config or MCTSConfig()
    ts = TreeSearch(state, config, random.Random(seed), tree)
    descend, expand = ts.descend, ts.expand
    values_only = value_fn(evaluator, config)
    for _ in range(config.num_simulations):
        found = descend()
        if found is None:
            continue
        leaf, path = found
        if values_only is not None:
            expand(leaf, path, None, values_only([leaf.state])[0])
        else:
            priors, values = evaluator.evaluate([leaf.state])
            expand(leaf, path, priors[0].tolist(), float(values[0]))
    return ts.result()


def search_many(
    states: Sequence[State], evaluator: Evaluator, config: MCTSConfig | None = None, seeds: Sequence[int | None] = ()
) -> list[SearchResult]:
    """Sequential searches, one by one (the reference `search_batch` must equal with virtual loss off)."""
    seeds = list(seeds) or [None] * len(states)
    return [search(s, evaluator, config, seed) for s, seed in zip(states, seeds, strict=True)]
