"""`selfplay solve`: value iteration or policy iteration on an enumerable game, with a report and checks."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import games
from games import State
from games.agent import Number
from selfplay.commands.gamearg import add_game_argument
from selfplay.trainers.tabular import opponent_policy
from training.run import check_writable
from training.tabular.dp import named_opponent, solve
from training.tabular.mdp import build_mdp, outcome_probabilities
from training.tabular.plots import plot_values
from training.tabular.space import enumerate_states
from training.tabular.table import save_table


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `solve` sub-command."""
    p = sub.add_parser(
        "solve",
        help="dynamic programming: value iteration or policy iteration (tic-tac-toe)",
        description="Solve the game as an MDP against a fixed opponent, or as a two-player game (self).",
    )
    add_game_argument(p, default="tictactoe")
    p.add_argument("--method", required=True, choices=("value-iteration", "policy-iteration"))
    p.add_argument(
        "--opponent",
        default="self",
        help="random, minimax, self (both sides optimise: minimax backups), or an agent spec with policy(state) (default self)",
    )
    p.add_argument("--symmetry", action="store_true", help="solve over symmetry classes, map the policy back")
    finite = Number(float).flag()
    p.add_argument("--gamma", type=finite, default=1.0, help="discount per step of the MDP (default 1.0)")
    p.add_argument("--tol", type=finite, default=1e-10, help="stop when the largest value change < tol (default 1e-10)")
    p.add_argument(
        "--evaluation",
        choices=("iterative", "linear"),
        default="iterative",
        help="policy iteration's evaluation: sweeps, or a numpy linear solve (default iterative)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of policy iteration's random initial policy (default 0)")
    p.add_argument("--max-states", type=int, default=200_000, help="refuse games with more positions (default 200000)")
    p.add_argument("--save", help="write the solution as a table (.npz) playable as tabular:PATH")
    p.add_argument(
        "--plot", help="PNG heat-map of the value of each move (default positions: empty board, first moves)"
    )
    p.add_argument(
        "--position",
        action="append",
        help="moves from the start for the plot, e.g. 'b2 a1' (repeatable; '' is the empty board)",
    )
    p.set_defaults(func=run)


def _wdl(o: dict[str, float]) -> str:
    return f"W {o['win']:.3f} D {o['draw']:.3f} L {o['loss']:.3f}"


def _positions(game: games.Game, texts: list[str] | None) -> list[tuple[State, str]]:
    """(position, label) for the plot: the given move sequences, or the start and every first move."""
    start = game.initial_state()
    if texts is None:
        texts = [""] + [start.action_to_string(a) for a in start.legal_actions()]
    positions = []
    for text in texts:
        state = start
        for move in text.replace(",", " ").split():
            for a in state.parse_move(move):
                state = state.apply(a)
        if state.is_terminal() or state.is_chance():
            raise ValueError(f"position {text!r} is not a decision position")
        positions.append((state, f"after {text}: " if text.strip() else "start: "))
    return positions


def run(args: argparse.Namespace) -> int:
    """Solve, print the report and the checks, then save and plot when asked."""

    if not 0.0 <= args.gamma <= 1.0:
        raise ValueError(f"--gamma must be in [0, 1], got {args.gamma}")
    if args.tol <= 0:
        raise ValueError(f"--tol must be > 0, got {args.tol:g}")
    for flag, path in (("--save", args.save), ("--plot", args.plot)):  # before the solve
        if path:
            check_writable(path, flag, make_parents=True)
    game = args.game.make()
    opponent = opponent_policy(args.opponent, game, args.seed)
    full = enumerate_states(game, max_states=args.max_states)
    kw = dict(
        opponent=opponent,
        gamma=args.gamma,
        tol=args.tol,
        seed=args.seed,
        evaluation=args.evaluation,
        full_space=full,
        max_states=args.max_states,
    )
    sol = solve(game, args.method, symmetry=args.symmetry, **kw)

    counts = full.counts()
    view = "two-player minimax backups" if args.opponent == "self" else f"MDP against a fixed {args.opponent} opponent"
    print(f"{game.name}: {args.method}, {view}, gamma {args.gamma:g}")
    states = f"positions: {counts['rows']} ({counts['decision']} to decide, {counts['terminal']} terminal)"
    if args.symmetry:
        states += f"; solved over {sol.rows_solved} symmetry classes"
    print(states)
    if args.method == "value-iteration":
        print(f"iterations: {sol.iterations} sweeps until the largest change < {args.tol:g}")
    else:
        if args.evaluation == "iterative":
            evaluations = f"{'+'.join(str(s) for s in sol.sweeps)} = {sum(sol.sweeps)} evaluation sweeps"
        else:
            evaluations = "each one dense linear solve per player"
        print(f"iterations: {sol.iterations} policy evaluations ({evaluations}); positions changed: {sol.changes}")
    print(f"backups: {sol.backups:,} single-position Bellman backups")
    lift = f", {sol.lift_s * 1000:.0f} ms mapping the policy back to every position" if args.symmetry else ""
    print(
        f"wall time: {sol.wall_s * 1000:.1f} ms solving, {sol.setup_s * 1000:.0f} ms enumerating and building the MDP{lift}"
    )
    v0, v1 = sol.start_values
    print(f"value of the empty board: {v0:+.6f} for player 0 (X); {v1:+.6f} for player 1 (O)")

    # Checks: the other method agrees; symmetry changes nothing; the greedy policy vs minimax and random.
    other = "policy-iteration" if args.method == "value-iteration" else "value-iteration"
    alt = solve(game, other, symmetry=args.symmetry, **kw)
    rows = full.decision_rows
    same_optimal = int((sol.optimal()[rows] == alt.optimal()[rows]).all(axis=1).sum())
    print(
        f"check: {other} gives max |ΔV| = {np.abs(sol.v - alt.v).max():.3g}, the same optimal actions in "
        f"{same_optimal}/{len(rows)} positions"
    )
    if args.symmetry:
        flat = solve(game, args.method, symmetry=False, **kw)
        print(
            f"check: without symmetry max |ΔQ| = {np.nanmax(np.abs(sol.q - flat.q)):.3g}, the same optimal actions in "
            f"{int((sol.optimal()[rows] == flat.optimal()[rows]).all(axis=1).sum())}/{len(rows)} positions; "
            f"{flat.wall_s * 1000:.1f} ms solving on all positions"
        )
    for name in ("minimax", "random"):
        mdp = build_mdp(full, named_opponent(full, name))
        choice = mdp.choice_from_q(sol.q)
        x, o = (outcome_probabilities(mdp, choice, p) for p in (0, 1))
        verdict = (
            f" -> never loses: {'yes' if max(x['loss'], o['loss']) < 1e-12 else 'NO'}" if name == "minimax" else ""
        )
        print(f"greedy policy vs {name}: as X {_wdl(x)}; as O {_wdl(o)}{verdict}")

    if args.save:
        meta = {"method": args.method, "opponent": args.opponent, "gamma": args.gamma, "symmetry": args.symmetry}
        print(f"table: tabular:{save_table(args.save, full, sol.q, meta)}")
    if args.plot:
        positions = _positions(game, args.position)
        optimal = sol.optimal()
        values, best = [], []
        for s, _ in positions:
            r = full.row(s)
            values.append({int(a): float(sol.q[r, a]) for a in s.legal_actions()})
            best.append({int(a) for a in np.flatnonzero(optimal[r])})
        title = f"{game.name}: {args.method}, opponent {args.opponent}, gamma {args.gamma:g}"
        states, labels = [s for s, _ in positions], [label for _, label in positions]
        print(f"plot: {plot_values(Path(args.plot), states, values, best, title, labels)}")
    return 0
