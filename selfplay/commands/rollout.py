"""`selfplay rollout POSITION | --db DB --game-id N --ply-index K`: a position's value by rollouts, with its error.

The agent (default `td:builtin` at 0-ply; `--ply P` sets its search) plays both sides of `--trials` games from
the position; each is scored cubeless from the side to move (or to roll), with gnubg's variance reduction
(`--no-vr`: without) and quasi-random first two rolls, optionally truncated after `--truncate` plies. Prints
the equity with its standard error and the win/gammon/backgammon chances (`--json`: the same as JSON, every
trial's equity too). `--cubeful`: money play with the doubling cube (`backgammon,cube=money` unless `--game`
names a money cube game; the position's cube from a gnubg Match ID, else centred), the agent making the cube
decisions too; the equity per unit of the cube as played and, where the side on roll may double, no double,
double/take and double/pass with the proper cube action (mcts/cubeful_rollout.py). Method: mcts/rollout.py;
timings: docs/results/td-backgammon.md ("Rollouts", "Cubeful rollouts").
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from games.agent import Number
from games.backgammon.state import BackgammonState
from games.base import Game, State, split_turns
from games.spec import GameSpec
from mcts.cubeful_rollout import CubefulRollout, cubeful_rollout
from mcts.rollout import RolloutResult, rollout
from selfplay.agents import AgentSpec, agent_class, make_agent
from selfplay.analysis import stored_record
from selfplay.commands.gamearg import add_game_argument

DEFAULT_AGENT = "td:builtin"
DEFAULT_TRIALS = 1296  # 36²: every pair of the first two rolls once


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `rollout` sub-command."""
    p = sub.add_parser(
        "rollout", help="a position's equity by rollouts (variance reduction, quasi-random dice; --cubeful: money play)"
    )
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
    p.add_argument("--cubeful", action="store_true",
                   help="cubeful money play: the agent doubles, takes and drops; the equity per unit of the cube, and "
                   "no double / double-take / double-pass with the cube action where the side on roll may double "
                   "(the game: backgammon,cube=money unless --game names a money cube game; no --truncate, no matches)")  # fmt: skip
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


def cubeful_game(spec: GameSpec | None) -> Game:
    """The money game with the cube that --cubeful rolls out in: `spec`'s if it is one, backgammon's with
    cube=money if `spec` is cubeless backgammon; ValueError (one line) for a match or a game without the cube."""
    spec = spec or GameSpec.parse("backgammon")
    game = spec.make()
    if game.cube is None:
        if spec.name != "backgammon":
            raise ValueError(f"--cubeful rolls out backgammon with the doubling cube; {spec} has no cube")
        game = spec.make(cube="money")
    if game.cube is not None and game.cube.kind != "money":
        raise ValueError(f"--cubeful is for money play; {GameSpec.of(game)} is a match (match-winning chances "
                         "are not rolled out yet: give --game backgammon,cube=money)")  # fmt: skip
    return game


def with_cube(state: State, game: Game) -> State:
    """A cubeless backgammon position as `game`'s (money, the cube centred); a state with the cube as it is."""
    if state.cube is not None:
        return state
    if not isinstance(state, BackgammonState) or not state.is_chance():
        raise ValueError(
            "--cubeful from a cubeless stored game takes a position before a roll; pick another --ply-index"
        )
    if state.turn < 0:  # the opening roll
        return game.initial_state()
    return game.from_position_id(state.position_id(), None, state.turn)  # type: ignore[attr-defined]


def start_position(args: argparse.Namespace) -> tuple[State, str]:
    """The position to roll out and its label, from POSITION or --db/--game-id/--ply-index (with --cubeful: in the
    money game with the cube, `cubeful_game`)."""
    if (args.position is None) == (args.db is None):
        raise ValueError("give a POSITION or --db DB --game-id N --ply-index K (one of the two)")
    if args.db is None:
        if args.game_id is not None or args.ply_index is not None:
            raise ValueError("--game-id and --ply-index go with --db DB")
        game = cubeful_game(args.game) if args.cubeful else (args.game or GameSpec.parse("backgammon")).make()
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
    if args.cubeful:
        if state.game.cube is not None and state.game.cube.kind != "money":
            raise ValueError(f"--cubeful is for money play; {record.label} is of a match (not rolled out yet)")
        state = with_cube(state, state.game if state.game.cube is not None else cubeful_game(None))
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


def cubeful_report(result: CubefulRollout, label: str, agent: str, state: State) -> str:
    """The cubeful rollout as lines: the equity as played, then no double / double-take / double-pass and the action."""
    r = result.played
    names = state.game.player_names
    rules = state.game.cube
    cube = state.cube
    owner = "centred" if cube is None or cube.owner is None else f"{names[cube.owner]}'s"
    money = ", ".join(w for w in ("Jacoby" if rules is not None and rules.jacoby else "",
                                  "beavers" if rules is not None and rules.beavers else "") if w)  # fmt: skip
    how = ", ".join(
        w
        for w in (
            f"{r.trials} trials",
            agent,
            "variance reduction" if r.variance_reduction else "no variance reduction",
            f"{r.stratify} quasi-random roll{'s' if r.stratify != 1 else ''}" if r.stratify else "",
            f"seed {r.seed}",
        )
        if w
    )
    lines = [f"cubeful rollout of {label}: {how}",
             f"money play{f' ({money})' if money else ''}, cube {result.cube} {owner}; equities per unit of the cube",
             f"equity for {names[r.player]} as played ({result.played_as or 'no cube decision'}): "
             f"{r.equity:+.4f} ± {r.equity_se:.4f} (s.e.)"]  # fmt: skip
    if result.no_double is not None and result.double_take is not None:
        nd, dt = result.no_double, result.double_take
        gain = result.take_minus_no_double
        lines += [f"  no double       {nd.equity:+.4f} ± {nd.equity_se:.4f}",
                  f"  double, take    {dt.equity:+.4f} ± {dt.equity_se:.4f}"
                  + (f"   (double/take - no double {gain[0]:+.4f} ± {gain[1]:.4f}, same dice)" if gain else ""),
                  "  double, pass    +1.0000",
                  f"proper cube action: {result.action()}"]  # fmt: skip
    lines.append(f"plies per trial {r.plies.mean():.1f}; {r.seconds:.1f} s")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Read the position, make the agent, roll out, print."""
    state, label = start_position(args)
    if state.game.cube is not None and not args.cubeful:
        raise ValueError(f"rollouts are cubeless unless --cubeful: {GameSpec.of(state.game)} has the doubling cube; "
                         "add --cubeful (money play) or roll out the game without the cube")  # fmt: skip
    spec = agent_spec(args.agent, args.ply)
    agent = make_agent(spec, state.game, seed=args.seed)
    bar: Any = None
    try:
        if not args.no_progress:
            from tqdm import tqdm

            choices = 2 if args.cubeful and state.cube is not None and state.cube.decision == "double" else 1
            bar = tqdm(total=args.trials * choices, desc="rollout", unit="trial", leave=False, file=sys.stderr)
        progress = bar.update if bar is not None else None
        result: RolloutResult | CubefulRollout
        if args.cubeful:
            result = cubeful_rollout(agent, state, trials=args.trials, seed=args.seed, variance_reduction=not args.no_vr,
                                     stratify=args.stratify, progress=progress, truncate=args.truncate)  # fmt: skip
        else:
            result = rollout(agent, state, trials=args.trials, truncate=args.truncate, seed=args.seed,
                             variance_reduction=not args.no_vr, stratify=args.stratify, progress=progress)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
        agent.close()
    if args.json:
        out = {"position": label, "agent": spec, **result.to_json()}
        sys.stdout.write(json.dumps(out) + "\n")
    elif isinstance(result, CubefulRollout):
        sys.stdout.write(cubeful_report(result, label, spec, state))
    else:
        sys.stdout.write(text_report(result, label, spec, state))
    return 0
