"""Elo ratings from stored games: Bradley–Terry maximum likelihood with a weak prior.

Model: player 0 (the first mover) scores against player 1 with probability
    P = 1 / (1 + 10^(-(r_0 - r_1 + a) / 400))
where a is an optional fitted first-player advantage (Elo). Draws count as half a point
(the score enters the likelihood as s·log P + (1 - s)·log(1 - P)). As in BayesElo, every pair
of agents that met gets one virtual draw (no advantage term), so ratings stay finite when one
agent wins every game; a very weak Gaussian prior (σ = 3000 Elo) keeps agents that never met
the anchor's group finite too. The fit is Newton's method on the (concave) log-posterior.

Agents never connected by games (two arenas in one database) have no common scale: `fit` splits
the games graph into its connected components ("groups") and rates each against its own anchor
(the requested one where the group has it, else `random`, else the group's first agent by name);
`format_table` prints one table per group under a warning, `plot_history` one panel per group, and
`RatingTable.los` refuses to compare agents of different groups.

Confidence intervals are from the curvature: the covariance is the inverse of the negative
Hessian at the maximum (with the anchor's rating fixed at 0), ±1.96σ for 95 %. The
likelihood of superiority of i over j is Φ((r_i − r_j) / σ_ij).
"""

from __future__ import annotations

import fnmatch
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np

from selfplay.arena.plots import plot_curves, plot_panels

K = math.log(10) / 400  # Elo -> natural logit
PRIOR_SIGMA = 3000.0


@dataclass
class Rating:
    """One agent's row in the ratings table."""

    agent: str
    elo: float
    ci95: float
    games: int = 0
    wins: int = 0
    draws: int = 0
    losses: int = 0
    first: tuple[int, int, int] = (0, 0, 0)  # W/D/L as player 0
    second: tuple[int, int, int] = (0, 0, 0)  # W/D/L as player 1
    pentanomial: tuple[int, int, int, int, int] = (0, 0, 0, 0, 0)  # pairs scoring 0, ½, 1, 1½, 2
    group: int = 0  # the connected group of agents it is rated in (RatingTable.anchors[group] = 0)

    @property
    def score(self) -> float:
        """Score fraction over all games."""
        return (self.wins + 0.5 * self.draws) / self.games if self.games else 0.0


@dataclass
class RatingTable:
    """Fitted ratings, their covariance and the first-player advantage.

    The agents fall into groups connected by games (`anchors[g]` is group g's anchor, rated 0; the
    group holding the requested anchor is group 0): ratings compare only within a group, and the
    covariance between groups is zero because nothing links them, not because they are known.
    """

    ratings: list[Rating]  # group by group, strongest first within each
    anchor: str  # group 0's anchor
    advantage: float | None  # fitted first-player advantage in Elo (group 0), or None when not fitted
    covariance: np.ndarray = field(repr=False)  # [M, M] over `order`, Elo²; block-diagonal by group
    order: list[str] = field(repr=False)
    anchors: list[str] = field(default_factory=list)  # by group
    advantages: list[float | None] = field(default_factory=list)  # by group

    @property
    def groups(self) -> int:
        """How many groups of agents never connected by games (1 when every agent is linked to the anchor)."""
        return max(1, len(self.anchors))

    def rating(self, agent: str) -> Rating:
        """The row of `agent`."""
        for r in self.ratings:
            if r.agent == agent:
                return r
        raise KeyError(f"no rating for agent {agent!r}")

    def los(self, a: str, b: str) -> float:
        """Likelihood that a is stronger than b (ValueError when no games connect them)."""
        if self.rating(a).group != self.rating(b).group:
            raise ValueError(f"{a} and {b} are never connected by games: their ratings are not comparable")
        i, j = self.order.index(a), self.order.index(b)
        c = self.covariance
        var = c[i, i] + c[j, j] - 2 * c[i, j]
        diff = self.rating(a).elo - self.rating(b).elo
        if var <= 0:
            return 0.5 if diff == 0 else float(diff > 0)
        return 0.5 * (1 + math.erf(diff / math.sqrt(2 * var)))


def fit_bradley_terry(
    games: Iterable[tuple[str, str, float]],
    anchor: str | None = "random",
    first_move_advantage: bool = False,
    prior_draws: float = 1.0,
) -> tuple[dict[str, float], np.ndarray, list[str], float | None]:
    """(elo by agent, covariance [M, M], agent order, advantage) from (agent0, agent1, score0) games."""
    groups: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0])  # (a0, a1) -> [n, score0]
    agents: set[str] = set()
    for a0, a1, s in games:
        g = groups[(a0, a1)]
        g[0] += 1
        g[1] += s
        agents.update((a0, a1))
    order = sorted(agents)
    if not order:
        return {}, np.zeros((0, 0)), [], None
    anchor_name = anchor if anchor in agents else order[0]
    free = [a for a in order if a != anchor_name]
    index = {a: i for i, a in enumerate(free)}
    n_params = len(free) + (1 if first_move_advantage else 0)

    rows = []  # (i, j, n, score_i, uses_advantage)
    for (a0, a1), (n, s) in groups.items():
        rows.append((index.get(a0), index.get(a1), n, s, True))
    met = {tuple(sorted(pair)) for pair in groups if pair[0] != pair[1]}
    for a, b in met:  # BayesElo-style virtual draws
        rows.append((index.get(a), index.get(b), prior_draws, 0.5 * prior_draws, False))

    def design(i: int | None, j: int | None, adv: bool) -> np.ndarray:
        v = np.zeros(n_params)
        if i is not None:
            v[i] += 1
        if j is not None:
            v[j] -= 1
        if adv and first_move_advantage:
            v[-1] = 1
        return v

    vectors = np.array([design(i, j, adv) for i, j, _, _, adv in rows]).reshape(len(rows), n_params)  # [G, P]
    n = np.array([r[2] for r in rows])  # [G]
    s = np.array([r[3] for r in rows])  # [G]
    ridge = 1.0 / (K * PRIOR_SIGMA) ** 2  # weak Gaussian prior, in logit units

    def log_posterior(x: np.ndarray) -> float:
        d = vectors @ x  # [G] logits
        return float(np.sum(s * -np.logaddexp(0, -d) + (n - s) * -np.logaddexp(0, d)) - 0.5 * ridge * x @ x)

    x = np.zeros(n_params)  # logit units
    for _ in range(100):
        d = vectors @ x
        p = 1 / (1 + np.exp(-d))
        grad = vectors.T @ (s - n * p) - ridge * x
        hess = -(vectors.T * (n * p * (1 - p))) @ vectors - ridge * np.eye(n_params)
        step = np.linalg.solve(hess, -grad)
        t, current = 1.0, log_posterior(x)
        while log_posterior(x + t * step) < current - 1e-12 and t > 1e-6:
            t /= 2
        x = x + t * step
        if np.max(np.abs(t * step)) < 1e-10:
            break
    d = vectors @ x
    p = 1 / (1 + np.exp(-d))
    hess = -(vectors.T * (n * p * (1 - p))) @ vectors - ridge * np.eye(n_params)
    cov_free = np.linalg.inv(-hess) / K**2  # Elo²
    elo = {anchor_name: 0.0}
    elo.update({a: float(x[index[a]] / K) for a in free})
    cov = np.zeros((len(order), len(order)))
    for a in free:
        for b in free:
            cov[order.index(a), order.index(b)] = cov_free[index[a], index[b]]
    advantage = float(x[-1] / K) if first_move_advantage else None
    return elo, cov, order, advantage


def fit(
    store,
    game: str,
    anchor: str = "random",
    first_move_advantage: bool = False,
    games: Sequence | None = None,
) -> RatingTable:
    """The rating table of every agent with stored games of `game` (or of the given games).

    Each group of agents connected by games is fitted on its own, against its own anchor
    (`group_anchor`): agents with no chain of games between them get no common scale.
    """
    stored = list(games) if games is not None else store.games(game=game)
    order = sorted({a for g in stored for a in g.agents})
    groups = connected_groups((g.agents for g in stored), anchor)
    group_of = {a: k for k, members in enumerate(groups) for a in members}
    elo: dict[str, float] = {}
    cov = np.zeros((len(order), len(order)))
    anchors: list[str] = []
    advantages: list[float | None] = []
    for k, members in enumerate(groups):
        anchors.append(group_anchor(members, anchor))
        e, c, o, adv = fit_bradley_terry(
            ((g.agents[0], g.agents[1], g.score(0)) for g in stored if group_of[g.agents[0]] == k),
            anchors[-1],
            first_move_advantage,
        )
        elo.update(e)
        advantages.append(adv)
        at = [order.index(a) for a in o]
        cov[np.ix_(at, at)] = c
    counts = {a: {"first": [0, 0, 0], "second": [0, 0, 0]} for a in order}
    pairs: dict[tuple, list] = defaultdict(list)
    for g in stored:
        for player, side in ((0, "first"), (1, "second")):
            sc = g.score(player)
            counts[g.agents[player]][side][0 if sc == 1 else 1 if sc == 0.5 else 2] += 1
        if g.pair is not None:
            pairs[(g.run, g.pairing, g.pair, tuple(sorted(g.agents)))].append(g)
    penta = {a: [0, 0, 0, 0, 0] for a in order}
    for games_of_pair in pairs.values():
        if len(games_of_pair) != 2 or games_of_pair[0].agents != games_of_pair[1].agents[::-1]:
            continue
        a = games_of_pair[0].agents[0]
        b = games_of_pair[0].agents[1]
        score_a = games_of_pair[0].score(0) + games_of_pair[1].score(1)  # 0 .. 2 in half points
        penta[a][int(round(score_a * 2))] += 1
        penta[b][int(round((2 - score_a) * 2))] += 1
    ratings = []
    for i, a in enumerate(order):
        f, sec = counts[a]["first"], counts[a]["second"]
        w, d, l_ = f[0] + sec[0], f[1] + sec[1], f[2] + sec[2]
        ratings.append(
            Rating(
                agent=a,
                elo=elo[a],
                ci95=1.96 * math.sqrt(max(cov[i, i], 0.0)),
                games=w + d + l_,
                wins=w,
                draws=d,
                losses=l_,
                first=tuple(f),
                second=tuple(sec),
                pentanomial=tuple(penta[a]),
                group=group_of[a],
            )
        )
    ratings.sort(key=lambda r: (r.group, -r.elo))
    return RatingTable(
        ratings,
        anchors[0] if anchors else anchor,
        advantages[0] if advantages else None,
        cov,
        order,
        anchors,
        advantages,
    )


def connected_groups(pairs: Iterable[tuple[str, str]], anchor: str | None = None) -> list[list[str]]:
    """The agents of the games graph (one edge per game's two agents) split into connected groups.

    Each group sorted by name; the group holding `anchor` first, then larger groups before smaller,
    then by first name.
    """
    parent: dict[str, str] = {}

    def root(a: str) -> str:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in pairs:
        parent.setdefault(a, a)
        parent.setdefault(b, b)
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    members: dict[str, list[str]] = defaultdict(list)
    for a in sorted(parent):
        members[root(a)].append(a)
    return sorted(members.values(), key=lambda m: (anchor not in m, -len(m), m[0]))


def group_anchor(members: Sequence[str], anchor: str | None) -> str:
    """A group's anchor: `anchor` where the group has it, else `random`, else its first agent by name."""
    for name in (anchor, "random"):
        if name in members:
            return name  # type: ignore[return-value]
    return sorted(members)[0]


def format_table(table: RatingTable, only: Sequence[str] | None = None) -> str:
    """The ratings as a text table, strongest first (`only`: glob patterns of the agents to list).

    Agents in groups never connected by games get one table per group (each with its own anchor)
    under a one-line warning, so no row is read against another group's scale.
    """
    shown = [r for r in table.ratings if matches(r.agent, only)]
    width = max([10] + [len(r.agent) for r in shown]) + 2
    head = (
        f"{'agent':<{width}}{'Elo':>7}{'±95%':>7}{'games':>7}{'score':>7}{'W/D/L':>14}{'draw':>6}"
        f"{'as first W/D/L':>16}{'as second W/D/L':>17}   pairs 0/½/1/1½/2"
    )
    n = table.groups
    lines = []
    if n > 1:
        lines.append(
            f"warning: these agents form {n} groups never connected by games; each group is rated against its own "
            "anchor, and ratings compare only within a group"
        )
    for k in range(n):
        rows = [r for r in shown if r.group == k]
        if n > 1 and not rows:
            continue
        if n > 1:
            lines += ([""] if len(lines) > 1 else []) + [f"group {k + 1} of {n}:"]
        lines.append(head)
        for r in rows:
            wdl = f"{r.wins}/{r.draws}/{r.losses}"
            draw = 100 * r.draws / r.games if r.games else 0.0
            lines.append(
                f"{r.agent:<{width}}{r.elo:>7.0f}{r.ci95:>7.0f}{r.games:>7}{100 * r.score:>6.1f}%{wdl:>14}{draw:>5.0f}%"
                f"{'/'.join(map(str, r.first)):>16}{'/'.join(map(str, r.second)):>17}   {'/'.join(map(str, r.pentanomial))}"
            )
        anchor = table.anchors[k] if table.anchors else table.anchor
        advantage = table.advantages[k] if table.advantages else table.advantage
        lines.append(f"anchor: {anchor} = 0 Elo; ±95% from the likelihood's curvature")
        if advantage is not None:
            lines.append(f"first-player advantage: {advantage:+.0f} Elo")
    return "\n".join(lines)


def matches(agent: str, patterns: Sequence[str] | None) -> bool:
    """Whether an agent identity matches one of the glob patterns (every agent when there are none)."""
    return not patterns or any(fnmatch.fnmatchcase(agent, p) for p in patterns)


def plot_history(
    store,
    game: str,
    path: str | Path | BinaryIO,
    anchor: str = "random",
    points: int = 20,
    only: Sequence[str] | None = None,
    games: Sequence | None = None,
) -> None:
    """A PNG of each agent's rating (±95 %) refitted on the first k games, k growing to all.

    `only`: glob patterns; just the agents matching one are drawn (the fit still uses every game).
    `games`: the stored games to use (default: every game of `game`).
    A point is drawn only while the agent is rated against its final group's anchor (before it is
    connected to that anchor by games its rating is on another scale). Groups never connected by
    games get a panel each, with its own anchor.
    """
    stored = list(games) if games is not None else store.games(game=game)
    final = fit(store, game, anchor=anchor, games=stored)
    cuts = sorted({max(1, round(len(stored) * (i + 1) / points)) for i in range(points)})
    history: dict[str, list[tuple[int, float, float]]] = defaultdict(list)
    for k in cuts:
        table = final if k == len(stored) else fit(store, game, anchor=anchor, games=stored[:k])
        for r in table.ratings:
            if table.anchors[r.group] == final.anchors[final.rating(r.agent).group]:
                history[r.agent].append((k, r.elo, r.ci95))
    panels = []
    for g, group_anchor_name in enumerate(final.anchors or [anchor]):
        curves = {
            a: tuple(zip(*rows, strict=True))
            for a, rows in sorted(history.items())
            if matches(a, only) and final.rating(a).group == g
        }
        if curves or final.groups == 1:
            panels.append((f"Elo ({group_anchor_name} = 0)", curves))
    xlabel, title = "games stored (in order of finishing)", f"{game}: ratings over time (±95%)"
    if final.groups == 1:
        plot_curves(path, panels[0][1], {}, xlabel, panels[0][0], title)
    else:
        plot_panels(
            path, panels, xlabel, f"{title}; {final.groups} groups never connected by games, each on its own scale"
        )
