"""`MCTSConfig`: every search hyper-parameter in one dataclass, documented field by field."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

SELECTIONS = ("uct", "puct")
ROOT_SELECTIONS = ("puct", "gumbel")
FPU_MODES = ("inf", "absolute", "parent")
CHANCE_MODES = ("stratified", "sample")


@dataclass(frozen=True)
class MCTSConfig:
    """Search options. Values inside the tree are normalised to [-1, 1] (payoffs / `game.max_payoff`)."""

    num_simulations: int = 400
    """Simulations per search (new ones: a reused tree keeps its earlier visits on top). One simulation
    descends from the root to a new decision node (evaluated once), a terminal, or a proven node."""

    selection: str = "uct"
    """'uct': Q + c_uct * sqrt(ln N / n) (priors ignored; classic rollout MCTS).
    'puct': Q + c(s) * P * sqrt(N) / (1 + n) (AlphaZero; uses the evaluator's priors).
    N is the parent's visit count (its own evaluation included), n the child's, Q the child's
    mean value from the view of the player choosing at the parent."""

    c_uct: float = 1.4
    """UCT exploration constant."""

    c_puct: float = 1.25
    """PUCT exploration constant (c_init in AlphaZero's c(s))."""

    c_base: float | None = None
    """None: c(s) = c_puct. A number: AlphaZero's visit-dependent c(s) = c_puct + ln((1 + N + c_base) / c_base)
    (AlphaZero used c_base = 19652)."""

    fpu: str | None = None
    """First-play urgency: how an unvisited child scores. 'inf': unvisited children are tried first, in
    action order. 'absolute': Q = fpu_value. 'parent': Q = the parent's mean value (mover's view) -
    fpu_reduction. None: 'inf' for UCT, 'absolute' (fpu_value, default 0 = AlphaZero) for PUCT.
    With UCT an unvisited child's whole score is that Q (no exploration term, which is infinite at n = 0);
    with PUCT the exploration term c(s) * P * sqrt(N) is added."""

    fpu_value: float = 0.0
    """The Q of unvisited children when fpu = 'absolute' (mover's view, normalised)."""

    fpu_reduction: float = 0.0
    """Subtracted from the parent's Q when fpu = 'parent'."""

    dirichlet_alpha: float = 0.3
    """Root noise concentration (AlphaZero: 0.3 chess, 0.03 Go; roughly 10 / legal moves)."""

    dirichlet_epsilon: float = 0.0
    """Root noise weight: root priors = (1 - eps) * P + eps * Dirichlet(alpha), drawn once per search (at the
    root's expansion, or at the start when the root is reused). 0 turns noise off (play); 0.25 for self-play."""

    chance: str = "stratified"
    """How a simulation passes a chance node. 'stratified': the outcome with the largest prob / (visits + 1),
    ties broken by a random order of the outcomes drawn once per chance node from the search's RNG (visit
    shares track the probabilities closely, so the chance node's visit-weighted value is a low-variance
    estimate of its expectation; a fixed order would bias chance nodes with few visits towards the outcomes
    the game lists first). 'sample': drawn by probability from the search's RNG."""

    solver: bool = False
    """Propagate proven values (MCTS-Solver): a decision node is proven when a child is proven at the best
    value possible (+1 normalised, mover's view) or all its children are proven (the best of them); a chance
    node when all its outcomes are proven (their expectation). Proven children are scored by their exact
    value, and simulations stop at proven non-root nodes, backing up the exact value."""

    root_selection: str = "puct"
    """How the root chooses where each simulation goes (with selection='puct'). 'puct': like every node.
    'gumbel': Gumbel-top-k with sequential halving (mcts/gumbel.py; Danihelka et al. 2022): no Dirichlet
    noise, the played action and an improved-policy target come from the search (SearchResult.gumbel_action,
    .improved_policy)."""

    gumbel_k: int = 16
    """'gumbel': how many root actions are considered (m; the top m of Gumbel noise + log prior)."""

    gumbel_noise: bool = True
    """'gumbel': sample the Gumbel noise (self-play); False: zero noise, the most promising m (play)."""

    c_visit: float = 50.0
    """'gumbel': σ(q̂) = (c_visit + max N) · c_scale · q̂ (mctx's defaults: 50 and 0.1)."""

    c_scale: float = 0.1
    """'gumbel': see c_visit."""

    forced_playouts: float = 0.0
    """KataGo's forced playouts (k; 0 turns them off): with selection='puct' and the PUCT root, a root child with
    fewer than sqrt(k · P · N_root) visits is visited next; the policy target then prunes them back
    (SearchResult.policy_target). KataGo uses k = 2 in self-play."""

    leaves_per_round: int = 1
    """search_batch only: leaves selected per tree per evaluator call. 1 gives results equal to sequential
    search with the same seeds. More than 1 uses virtual loss to spread the leaves; a descent that reaches a
    leaf already waiting for evaluation ends that tree's round early."""

    virtual_loss: int = 1
    """With leaves_per_round > 1: each pending descent adds this many visits, each counted as a loss
    (-1) for the player who chose the edge, until its leaf's value is backed up."""

    def __post_init__(self) -> None:
        if self.num_simulations < 1:
            raise ValueError(f"num_simulations must be >= 1, got {self.num_simulations}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {SELECTIONS}, got {self.selection!r}")
        if self.fpu is not None and self.fpu not in FPU_MODES:
            raise ValueError(f"fpu must be one of {FPU_MODES} or None, got {self.fpu!r}")
        if self.chance not in CHANCE_MODES:
            raise ValueError(f"chance must be one of {CHANCE_MODES}, got {self.chance!r}")
        if not 0.0 <= self.dirichlet_epsilon <= 1.0:
            raise ValueError(f"dirichlet_epsilon must be in [0, 1], got {self.dirichlet_epsilon}")
        if self.dirichlet_epsilon > 0 and self.dirichlet_alpha <= 0:
            raise ValueError(f"dirichlet_alpha must be > 0, got {self.dirichlet_alpha}")
        if self.leaves_per_round < 1:
            raise ValueError(f"leaves_per_round must be >= 1, got {self.leaves_per_round}")
        if self.virtual_loss < 1:
            raise ValueError(f"virtual_loss must be >= 1, got {self.virtual_loss}")
        if self.forced_playouts < 0:
            raise ValueError(f"forced_playouts must be >= 0, got {self.forced_playouts}")
        if self.root_selection not in ROOT_SELECTIONS:
            raise ValueError(f"root_selection must be one of {ROOT_SELECTIONS}, got {self.root_selection!r}")
        if self.root_selection == "gumbel" and self.selection != "puct":
            raise ValueError("root_selection='gumbel' needs selection='puct' (it reads the priors)")
        if self.gumbel_k < 1 or self.c_visit < 0 or self.c_scale < 0:
            raise ValueError(f"gumbel_k must be >= 1, c_visit and c_scale >= 0, got {self.gumbel_k}, "
                             f"{self.c_visit}, {self.c_scale}")  # fmt: skip
        if self.c_base is not None and self.c_base <= 0:
            raise ValueError(f"c_base must be > 0 or None, got {self.c_base}")

    @property
    def fpu_mode(self) -> str:
        """The first-play urgency in force ('inf', 'absolute' or 'parent')."""
        if self.fpu is not None:
            return self.fpu
        return "inf" if self.selection == "uct" else "absolute"

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> MCTSConfig:
        """A config from a dict (a TOML table, say); unknown keys are an error naming the known ones."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown MCTS options {unknown}; known: {sorted(known)}")
        return cls(**values)
