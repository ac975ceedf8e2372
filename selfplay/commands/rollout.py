"""`selfplay rollout POSITION | --db DB --game-id N --ply-index K`: a position's value by rollouts, with its error.

The agent (default `td:builtin` at 0-ply; `--ply P` sets its search) plays both sides of `--trials` games from
the position; each is scored cubeless from the side to move (or to roll), with gnubg's variance reduction
(`--no-vr`: without) and quasi-random first two rolls, optionally truncated after `--truncate` plies. Prints
the equity with its standard error and the win/gammon/backgammon chances (`--json`: the same as JSON, every
trial's equity too). Method: mcts/rollout.py; timings: docs/results/td-backgammon.md ("Rollouts").
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from games.agent import Number
from games.base import State, split_turns
from games.spec import GameSpec
from mcts.rollout import RolloutResult, rollout
from selfplay.agents import AgentSpec, agent_class, make_agent
from selfplay.analysis import stored_record
from selfplay.commands.gamearg import add_game_argument

DEFAULT_AGENT = "td:builtin"
DEFAULT_TRIALS = 1296  # 36²: every pair of the first two rolls once


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `rollout` sub-command."""
    p = sub.add_parser("rollout", help="a position's equity by rollouts (variance reduction, quasi-random dice)")
    p.add_argument("position", nargs="?", help="the position in the game's notation (backgammon: a Position ID, "
                   "'PID O 31', or gnubg's PID:MATCHID)")  # fmt: skip
    add_game_argument(p, default="backgammon", what="the position's game")
    p.add_argument("--db", default=None, help="an arena database to take the position from (with --game-id)")
    p.add_argument("--game-id", type=int, default=None, help="the stored game's id (selfplay arena export lists them)")
    p.add_argument("--ply-index", type=Number(int, low=0).flag(), default=None,
                   help="with --db: the position after this many plays of the stored game (0: its start)")  # fmt: skip
    p.add_argument("--agent", default=DEFAULT_AGENT, help=f"the agent playing both sides (default {DEFAULT_AGENT})")
    p.add_argument("--trials", type=Number(int, low=1).flag(), default=DEFAULT_TRIALS,
                   help=f"games played out (default {DEFAULT_TRIALS} = 36²; fewer for a quick look)")  # fmt: skip
    p.add_argument("--ply", type=Number(int, low=0).flag(), default=None,
                   help="the agent's search depth in the trials (its ply option; default 0; the luck stays 0-ply)")  # fmt: skip
    p.add_argument(
        "--truncate",
        type=Number(int, low=0).flag(),
        default=0,
        help="stop each trial after this many plies and take the evaluator's value (0: play to the end)",
    )
    p.add_argument("--seed", type=int, default=0, help="the dice's seed (the same seed, the same result)")
    p.add_argument("--no-vr", action="store_true", help="no variance reduction (plain Monte Carlo)")
    p.add_argument("--stratify", type=int, choices=(0, 1, 2), default=2,
                   help="how many first rolls are quasi-random (stratified across trials; default 2)")  # fmt: skip
    p.add_argument("--cubeful", action="store_true", help="cubeful rollouts (not available yet: refused)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def agent_spec(text: str, ply: int | None) -> str:
    """The agent's spec with the rollout's ply: `--ply P` sets the kind's ply option; otherwise 0 unless the spec
    names one (a rollout plays at 0-ply by default); ValueError for --ply with a kind that has no ply option."""
    spec = AgentSpec.parse(text)
    types = agent_class(spec.kind).option_types or {}
    if "ply" not in types:
        if ply is not None:
            raise ValueError(
                f"--ply sets the agent's ply option, which {spec.kind!r} agents do not have (td, gnubg do)"
            )
        return str(spec)
    options = spec.options
    if ply is not None or "ply" not in options:
        options["ply"] = str(ply or 0)
    return str(AgentSpec(spec.kind, spec.arg, tuple(options.items())))


def start_position(args: argparse.Namespace) -> tuple[State, str]:
    """The position to roll out and its label, from POSITION or --db/--game-id/--ply-index."""
    if (args.position is None) == (args.db is None):
        raise ValueError("give a POSITION or --db DB --game-id N --ply-index K (one of the two)")
    if args.db is None:
        if args.game_id is not None or args.ply_index is not None:
            raise ValueError("--game-id and --ply-index go with --db DB")
        game = (args.game or GameSpec.parse("backgammon")).make()
        return game.parse_position(args.position), args.position
    if args.game_id is None or args.ply_index is None:
        raise ValueError("--db needs --game-id N (the stored game) and --ply-index K (the plays before the position)")
    record = stored_record(args.db, args.game_id)
    state, plays = record.start, 0
    for turn_start, turn in split_turns(record.start, record.actions):
        if plays == args.ply_index:
            break
        state = turn_start
        for a in turn:
            state = state.apply(a)
        if not turn_start.is_chance():
            plays += 1
    if plays < args.ply_index or state.is_terminal():
        last = plays - 1 if state.is_terminal() else plays  # the position after the last play may be the end
        raise ValueError(f"{record.label} has {plays} plays; --ply-index must be 0..{last} (a position in play)")
    return state, f"{record.label}, after {plays} plays"


def text_report(result: RolloutResult, label: str, agent: str, state: State) -> str:
    """The rollout as a table: equity ± s.e., then the win/gammon/backgammon chances of each side."""
    names = state.game.player_names
    me, other = names[result.player], names[1 - result.player]
    how = ", ".join(
        w
        for w in (
            f"{result.trials} trials",
            agent,
            "variance reduction" if result.variance_reduction else "no variance reduction",
            f"{result.stratify} quasi-random roll{'s' if result.stratify != 1 else ''}" if result.stratify else "",
            f"truncated at {result.truncate} plies" if result.truncate else "",
            f"seed {result.seed}",
        )
        if w
    )
    lines = [f"rollout of {label}: {how}",
             f"equity for {me}: {result.equity:+.4f} ± {result.equity_se:.4f} (s.e.)"]  # fmt: skip
    probs = result.probabilities()
    if probs is not None:
        m = (result.values.shape[1] - 1) // 2
        heads = [k for k in probs if k.startswith("win")]
        header = f"{'':>12}" + "".join(f"{h.replace('win', '').strip() or 'win':>18}" for h in heads)
        lines.append(header)
        for side, prefix in ((me, "win"), (other, "lose")):
            cells = []
            for k in range(1, m + 1):
                name = heads[k - 1].replace("win", prefix, 1)
                p, se = probs[name]
                cells.append(f"{100 * p:>9.2f}% ± {100 * se:4.2f}")
            lines.append(f"{side:>12}" + "".join(f"{c:>18}" for c in cells))
    lines.append(f"plies per trial {result.plies.mean():.1f}; {result.seconds:.1f} s")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Read the position, make the agent, roll out, print."""
    if args.cubeful:
        raise ValueError("--cubeful is not available yet: rollouts are cubeless (money-play cubeful rollouts to come)")
    state, label = start_position(args)
    spec = agent_spec(args.agent, args.ply)
    agent = make_agent(spec, state.game, seed=args.seed)
    bar: Any = None
    try:
        if not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(total=args.trials, desc="rollout", unit="trial", leave=False, file=sys.stderr)
        result = rollout(agent, state, trials=args.trials, truncate=args.truncate, seed=args.seed,
                         variance_reduction=not args.no_vr, stratify=args.stratify,
                         progress=bar.update if bar is not None else None)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
        agent.close()
    if args.json:
        out = {"position": label, "agent": spec, **result.to_json()}
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        sys.stdout.write(text_report(result, label, spec, state))
    return 0
