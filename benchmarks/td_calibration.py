"""How far backgammon agents' position values are from gnubg's, by kind of position: bias and spread of equity.

    .venv/bin/python benchmarks/td_calibration.py --db runs/pos60.sqlite --positions 800 \\
        --cache runs/calib.json --agents td:builtin,ply=0 td:builtin --show 5

`selfplay bench move-error` says how much equity an agent's choices lose; this says where its values go wrong.
Positions: afterstates (a play made, the other side to roll) replayed from the games of an arena
database and drawn with --seed. Judge: gnubg's cubeless outputs at --judge-ply (cached in --cache),
turned into the equity of the side that has just moved; gnubg 0-ply's own row is the reference. For each agent (a `td:` spec, valued at its own
ply, with its own options) the table gives, per kind of position, the mean of (agent − judge) and its
root mean square; with --outputs, the same for the six probabilities of agents that play at 0-ply.

Kinds (`games.backgammon.features.position_kind`): `race` (no contact); `backgame` (contact, and some side
holds two or more points in the other side's home board: a backgame's deep anchors or a two-point holding
game); `contact` (the rest).
--show K draws the K positions where the first agent is furthest from the judge.

--rollouts N asks whether the first agent's values are even right for its own play: from the first
--rollout-positions afterstates of each kind it plays N games against itself (as its spec plays: give a
0-ply one), and compares its value and the judge's with the mean outcome; the root mean square is
corrected for the rollouts' own noise (the mean of each position's sample variance / N is subtracted from
the mean squared difference). A value far from its own rollouts where the judge is near them is a value
the network has not learnt yet, not a difference of style.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sqlite3
from pathlib import Path

import numpy as np
from tqdm import tqdm

import games
from games.backgammon import BackgammonState
from games.backgammon.features import POSITION_KINDS, position_kind
from games.base import CHANCE, sample_outcome
from selfplay.agents import make_agent
from selfplay.analysis.records import chance_afterstates, stored_states
from selfplay.baselines.gnubg import Gnubg, GnubgError, eval_context, gnubg_board
from training.run import atomic_write
from training.td.agent import TDAgent
from training.td.lookahead import forward, outputs
from training.td.search import afterstate_equity
from training.threads import torch_threads

OUTPUT_NAMES = ("win", "win g", "win bg", "loss", "lose g", "lose bg")


def sample_afterstates(db: Path, n: int, seed: int) -> list[BackgammonState]:
    """`n` afterstates of plays (the other side to roll) drawn with `seed` from the database's games."""
    found = [b for states in stored_states(db, games.make("backgammon")) for b in chance_afterstates(states)]
    drawn = random.Random(seed).sample(range(len(found)), min(n, len(found)))
    return [found[i] for i in sorted(drawn)]  # type: ignore[misc]


def judged_outputs(gnubg: Gnubg, states: list[BackgammonState], ply: int, cache: Path | None) -> np.ndarray:
    """gnubg's six cumulative outputs [N, 6] (OUTPUT_NAMES) for the side that has just moved, at `ply`."""
    got: dict[str, list[float]] = json.loads(cache.read_text()) if cache and cache.exists() else {}
    rows = []
    for s in states:
        key = f"{s.position_id()}:{s.turn}:{ply}"
        if key not in got:
            got[key] = gnubg.probabilities(gnubg_board(s), eval_context(ply=ply))  # the side on roll's view
        w, wg, wbg, lg, lbg = got[key]
        rows.append([1.0 - w, lg, lbg, w, wg, wbg])
    if cache:
        atomic_write(cache, json.dumps(got))
    return np.array(rows)


def equity(v: np.ndarray) -> np.ndarray:
    """Cubeless equity of cumulative outputs [N, 6]: P(win) + P(gammon+) + P(bg) − the same three losses."""
    return v[:, 0] + v[:, 1] + v[:, 2] - v[:, 3] - v[:, 4] - v[:, 5]


def agent_values(agent: TDAgent, states: list[BackgammonState]) -> tuple[np.ndarray, np.ndarray | None]:
    """(equity [N] for the side that has just moved at the agent's ply, its 0-ply outputs [N, 6] or None)."""
    eq = np.array([afterstate_equity(agent.net, agent.head, s, 1 - s.turn, agent.ply) for s in states])
    if agent.ply != 0 or agent.head.n != 6:
        return eq, None
    outs = np.concatenate([outputs(forward(agent.net, [s], 1 - s.turn)) for s in states])
    return eq, outs


def rollout_outcomes(agent: TDAgent, state: BackgammonState, n: int, rng: random.Random) -> np.ndarray:
    """The payoffs [n] for the side that has just moved of `n` games the agent plays against itself from `state`."""
    mover = 1 - state.turn
    out = np.empty(n)
    for r in range(n):
        s = state
        while not s.is_terminal():
            s = s.apply(sample_outcome(s, rng) if s.current_player == CHANCE else agent.act(s))
        out[r] = s.returns()[mover]
    return out


def self_consistency(
    agent: TDAgent,
    states: list[BackgammonState],
    kinds: np.ndarray,
    judge_eq: np.ndarray,
    n: int,
    per_kind: int,
    seed: int,
) -> None:
    """Print, by kind, how far the agent's and the judge's values are from the mean of the agent's own rollouts."""
    rng = random.Random(seed)
    print(f"\nself-consistency: {n} rollouts of the first agent's own play from up to {per_kind} afterstates per kind")
    print(
        f"{'kind':10s} {'n':>4s} {'noise var':>9s} {'agent − rollouts bias/rms':>26s} {'judge − rollouts bias/rms':>26s}"
    )
    for k in POSITION_KINDS:
        idx = np.flatnonzero(kinds == k)[:per_kind]
        if len(idx) == 0:
            continue
        values = np.array(
            [afterstate_equity(agent.net, agent.head, states[i], 1 - states[i].turn, agent.ply) for i in idx]
        )
        outcomes = [rollout_outcomes(agent, states[i], n, rng) for i in tqdm(idx, desc=f"{k} rollouts", leave=False)]
        mean = np.array([o.mean() for o in outcomes])
        noise = float(np.mean([o.var(ddof=1) / n for o in outcomes])) if n > 1 else 0.0
        cells = []
        for v in (values, judge_eq[idx]):
            d = v - mean
            cells.append(f"{d.mean():+.3f} / {math.sqrt(max((d**2).mean() - noise, 0.0)):.3f}")
        print(f"{k:10s} {len(idx):4d} {noise:9.4f} {cells[0]:>26s} {cells[1]:>26s}")


def main() -> None:
    """Judge the afterstates, value them with each agent, print the tables."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", type=Path, required=True, help="an arena database of backgammon games")
    p.add_argument("--positions", type=int, default=800)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--judge-ply", type=int, default=2)
    p.add_argument("--cache", type=Path, default=None, help="JSON file of gnubg's outputs, reused across runs")
    p.add_argument("--agents", nargs="+", required=True, help="td: specs")
    p.add_argument("--outputs", action="store_true", help="also the six probabilities (0-ply agents)")
    p.add_argument("--show", type=int, default=0, help="draw the first agent's K furthest positions")
    p.add_argument("--rollouts", type=int, default=0, help="N games of the first agent's own play per position")
    p.add_argument("--rollout-positions", type=int, default=50, help="afterstates of each kind to roll out")
    args = p.parse_args()
    if not args.db.is_file():
        p.error(f"--db {args.db}: no such file (give an arena database of backgammon games)")
    torch_threads(1)
    game = games.make("backgammon")
    agents = []
    for spec in args.agents:
        try:
            agents.append(make_agent(spec, game, seed=args.seed))
        except ValueError as e:  # AgentSpecError, CheckpointError
            p.error(f"--agents {spec}: {e}")
    for spec, a in zip(args.agents, agents, strict=True):
        if not isinstance(a, TDAgent):
            p.error(f"--agents {spec}: not a td: agent (this benchmark reads a network's values)")
    try:
        states = sample_afterstates(args.db, args.positions, args.seed)
        with Gnubg(timeout=600.0) as gnubg:
            judge = judged_outputs(gnubg, states, args.judge_ply, args.cache)
            gnubg0 = judged_outputs(gnubg, states, 0, args.cache) if args.judge_ply else judge
    except (sqlite3.Error, ValueError, GnubgError) as e:
        p.error(f"{args.db}: {e}")
    judge_eq = equity(judge)
    kinds = np.array([position_kind(s.boards) for s in states])
    counts = ", ".join(f"{int((kinds == k).sum())} {k}" for k in POSITION_KINDS)
    print(f"{len(states)} afterstates ({counts}), judged by gnubg {args.judge_ply}-ply; agent − judge, equity:")
    print(f"{'agent':50s} " + " ".join(f"{k + ' bias/rms':>20s}" for k in ("all", *POSITION_KINDS)))
    first_err = None
    rows = [(spec, *agent_values(agent, states)) for spec, agent in zip(args.agents, agents, strict=True)]
    for spec, eq, outs in [*rows, ("gnubg 0-ply (reference)", equity(gnubg0), None)]:
        err = eq - judge_eq
        first_err = err if first_err is None else first_err
        cells = []
        for k in ("all", *POSITION_KINDS):
            m = np.ones(len(states), bool) if k == "all" else kinds == k
            cells.append(f"{err[m].mean():+.3f} / {math.sqrt((err[m] ** 2).mean()):.3f}" if m.any() else "—")
        print(f"{spec:50s} " + " ".join(f"{c:>20s}" for c in cells))
        if args.outputs and outs is not None:
            d = outs - judge
            print("    outputs bias/rms: " + ", ".join(
                f"{name} {d[:, i].mean():+.3f}/{math.sqrt((d[:, i] ** 2).mean()):.3f}" for i, name in enumerate(OUTPUT_NAMES)
            ))  # fmt: skip
    if args.show and first_err is not None:
        for i in np.argsort(-np.abs(first_err))[: args.show]:
            s = states[i]
            print(f"\n{args.agents[0]}: {first_err[i] + judge_eq[i]:+.3f}, gnubg {judge_eq[i]:+.3f} ({kinds[i]}), "
                  f"for the side that has just moved; Position ID {s.position_id()}")  # fmt: skip
            print(s.render(viewer=1 - s.turn))
    if args.rollouts:
        self_consistency(agents[0], states, kinds, judge_eq, args.rollouts, args.rollout_positions, args.seed)


if __name__ == "__main__":
    main()
