"""`selfplay arena [run|sprt|export]`: matches between agents, stored in SQLite.

    selfplay arena --game tictactoe --agents random minimax mcts:sims=200 --games 40
    selfplay arena --game checkers --gauntlet alphabeta:depth=4 --agents random alphabeta:depth=2
    selfplay arena --game backgammon,cube=money --agents td:builtin gnubg:ply=0 --games 1000
    selfplay arena --game backgammon --match 7 --agents td:builtin gnubg:ply=0 --games 200
    selfplay arena sprt mcts:sims=400 mcts:sims=200 --game tictactoe --elo0 0 --elo1 50
    selfplay arena sprt td:builtin,ply=0 pubeval --game backgammon --luck --ppg0 0 --ppg1 0.1
    selfplay arena export --pdn out.pdn
    selfplay arena export --mat out.mat --game backgammon,match=7
`run` is the default mode, so `selfplay arena --game ...` plays a round robin or gauntlet. `--game`
takes options (`NAME,key=value,...`); the game's canonical spec is its identity in the store, so a
cubeless and a money session are rated apart. A money session's table adds points per game ± one
standard error; with `--match N` every arena game is a whole N-point match (results: match wins).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections import defaultdict
from pathlib import Path

from tqdm import tqdm

from games.agent import Number
from games.spec import GameSpec, GameSpecError, has_option
from selfplay.agents import canonical_spec
from selfplay.arena import ratings
from selfplay.arena.evaluate import Tally, play_scheduled
from selfplay.arena.export import export_records
from selfplay.arena.luck import DEFAULT_AGENT as LUCK_AGENT
from selfplay.arena.luck import games_luck, is_backgammon, make_evaluator
from selfplay.arena.mat_export import mat_sessions, write_sessions
from selfplay.arena.match import GameRecord
from selfplay.arena.runner import (
    RAY_CHUNK,
    Task,
    TaskKeys,
    canonical_specs,
    check_specs,
    make_task,
    pairings,
    parse_openings,
    run_key,
    schedule,
)
from selfplay.arena.sprt import SPRT, MeanSPRT
from selfplay.arena.stats import HeadToHead
from selfplay.arena.store import Store
from selfplay.commands.gamearg import add_game_argument
from selfplay.commands.ratings import check_plot_path
from training.parallel import BACKENDS, prepare_backend
from training.run import check_writable

MODES = ("run", "sprt", "export")
MAX_WORKERS_PER_CPU = 4  # local worker processes beyond this many per CPU only slow the games down
ELO, RATE, SECONDS = Number(float).flag(), Number(float, above=0, below=1).flag(), Number(float, above=0).flag()


def register(sub: argparse._SubParsersAction) -> None:
    """Add `arena` with its modes."""
    p = sub.add_parser(
        "arena",
        help="play agents against each other, store the games, print ratings",
        description="Modes: run (default; round robin or gauntlet), sprt, export.",
    )
    modes = p.add_subparsers(dest="mode", metavar="MODE")
    modes.required = True

    run_p = modes.add_parser("run", help="round robin (--agents) or gauntlet (--gauntlet) [default mode]")
    _common(run_p)
    run_p.add_argument("--agents", nargs="+", required=True, metavar="SPEC", help="agent specs, e.g. random minimax")
    run_p.add_argument("--gauntlet", metavar="SPEC", help="play only this challenger against each of --agents")
    run_p.add_argument("--games", type=int, default=20, help="games per pairing, in colour-swapped pairs (default 20)")
    run_p.add_argument(
        "--resume", action="store_true", help="finish (or, with a larger --games, extend) this schedule in the DB"
    )
    run_p.add_argument("--plot", metavar="PNG", help="afterwards, draw each agent's rating over the stored games")
    run_p.set_defaults(func=run)

    sprt_p = modes.add_parser("sprt", help="play pairs until the SPRT accepts H0 (elo0) or H1 (elo1)")
    sprt_p.add_argument("agent_a", metavar="A", help="the agent under test")
    sprt_p.add_argument("agent_b", metavar="B", help="the baseline")
    _common(sprt_p)
    sprt_p.add_argument("--elo0", type=ELO, default=0.0, help="Elo of H0 (default 0)")
    sprt_p.add_argument("--elo1", type=ELO, default=10.0, help="Elo of H1 (default 10)")
    sprt_p.add_argument("--alpha", type=RATE, default=0.05, help="false-positive rate (default 0.05)")
    sprt_p.add_argument("--beta", type=RATE, default=0.05, help="false-negative rate (default 0.05)")
    sprt_p.add_argument("--max-pairs", type=int, default=20000, help="stop undecided after this many pairs")
    sprt_p.add_argument("--luck", action="store_true",
                        help="backgammon: test the luck-adjusted ppg of the pairs (H0 ppg0, H1 ppg1) instead of Elo")  # fmt: skip
    sprt_p.add_argument("--luck-agent", default=None, metavar="SPEC",
                        help=f"with --luck: the luck's reference evaluator (default {LUCK_AGENT})")  # fmt: skip
    sprt_p.add_argument("--ppg0", type=ELO, default=None, help="with --luck: A's ppg under H0 (default 0)")
    sprt_p.add_argument("--ppg1", type=ELO, default=None, help="with --luck: A's ppg under H1 (default 0.1)")
    sprt_p.set_defaults(func=run_sprt)

    export_p = modes.add_parser("export", help="export stored games (checkers: PDN; backgammon: gnubg .mat)")
    target = export_p.add_mutually_exclusive_group(required=True)
    target.add_argument("--pdn", metavar="FILE", help="write the checkers games here as PDN")
    target.add_argument("--mat", metavar="FILE",
                        help="write backgammon matches / money sessions as gnubg .mat text (several: FILE-001.mat, ...)")  # fmt: skip
    export_p.add_argument("--db", default="arena.sqlite", help="arena database (default arena.sqlite)")
    add_game_argument(export_p, what="the stored games to export (default: checkers for --pdn, every backgammon "
                      "variant for --mat)")  # fmt: skip
    export_p.add_argument("--game-id", type=int, default=None, metavar="N", help="only the stored game with this id")
    export_p.set_defaults(func=run_export)


def _common(p: argparse.ArgumentParser) -> None:
    add_game_argument(p, required=True, what="the game to play")
    p.add_argument("--match", type=int, default=None, metavar="N",
                   help="play N-point matches (the game's match=N option): each arena game is a whole match")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed for chance, openings and agents (default 0)")
    p.add_argument("--workers", type=int, default=1,
                   help="worker processes, or Ray tasks with --backend ray (0: every CPU; default 1)")  # fmt: skip
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="where games run: local processes (default) or a Ray cluster (docs/distributed.md)")  # fmt: skip
    p.add_argument("--ray-address", default=None, metavar="auto|HOST:PORT",
                   help="the Ray cluster (default: a running local one, else a new local one)")  # fmt: skip
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help=f"games per task sent to a worker (default 1 local, {RAY_CHUNK} Ray)")  # fmt: skip
    p.add_argument("--db", default="arena.sqlite", help="arena database (default arena.sqlite)")
    p.add_argument("--openings", default="auto", help="auto (the game's book), none, or random:K (default auto)")
    p.add_argument("--move-time", type=SECONDS, default=None, metavar="S", help="forfeit a move slower than S seconds")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def execution(args: argparse.Namespace) -> tuple[int, str, str | None, int]:
    """(workers, backend, ray address, chunk) of --workers/--backend/--ray-address/--chunk, checked; --db writable."""
    check_writable(args.db, "--db")  # before any game is played
    if args.workers < 0:
        raise ValueError(f"--workers {args.workers}: give a number of worker processes >= 1 (0: one per CPU)")
    cpus = os.cpu_count() or 1
    if args.backend == "local" and args.workers > MAX_WORKERS_PER_CPU * cpus:
        raise ValueError(f"--workers {args.workers}: this machine has {cpus} CPUs; give at most "
                         f"{MAX_WORKERS_PER_CPU * cpus} local worker processes (0: one per CPU)")  # fmt: skip
    prepare_backend(args.backend, args.ray_address)
    chunk = args.chunk if args.chunk is not None else (RAY_CHUNK if args.backend == "ray" else 1)
    if chunk < 1:
        raise ValueError(f"--chunk must be >= 1, got {chunk}")
    return args.workers, args.backend, args.ray_address, chunk


def capped(ex: tuple[int, str, str | None, int], games: int) -> tuple[int, str, str | None, int]:
    """`execution`'s tuple with no more workers than tasks of `games` games (said on stderr when --workers was more)."""
    workers, backend, address, chunk = ex
    tasks = max(1, -(-games // chunk))
    if workers > tasks:
        print(f"--workers {workers}: {games} games to play, in {tasks} tasks of up to {chunk}: using {tasks} "
              f"worker{'s' if tasks > 1 else ''}", file=sys.stderr)  # fmt: skip
        workers = tasks
    elif workers == 0 and backend == "local":
        workers = min(os.cpu_count() or 1, tasks)
    return workers, backend, address, chunk


def resolve_game(args: argparse.Namespace) -> GameSpec:
    """The canonical spec of --game with --match N laid over it; a one-line error where that cannot be."""
    spec: GameSpec = args.game
    if args.match is None:
        return spec
    if not has_option(spec.name, "match"):
        raise ValueError(f"--match: {spec.name} has no match play (it has no 'match' option); drop --match")
    if args.match < 1:
        raise ValueError(f"--match must be a match length >= 1 (points), got {args.match}")
    options = spec.options
    if "match" in options and options["match"] not in (args.match, str(args.match)):
        raise ValueError(f"--match {args.match} contradicts --game {args.game}; give the match length once")
    try:
        return spec.with_options(match=args.match) if "match" not in options else spec
    except GameSpecError as e:
        raise ValueError(f"--match {args.match} with --game {args.game}: {e}") from None


def default_mode(argv: list[str]) -> list[str]:
    """`arena --game ...` means `arena run --game ...`."""
    if argv[:1] == ["arena"] and (len(argv) == 1 or argv[1] not in (*MODES, "-h", "--help")):
        return ["arena", "run", *argv[1:]]
    return argv


def run(args: argparse.Namespace) -> int:
    """Play the schedule (or what is missing of it), then print the results and ratings."""
    spec = resolve_game(args)
    ex = execution(args)
    # Canonical specs, sorted: the same agents in any order or spelling are the same schedule (issue 43).
    specs = canonical_specs(args.agents)
    gauntlet = None if args.gauntlet is None else str(canonical_spec(args.gauntlet))
    if gauntlet is not None and gauntlet not in specs:
        specs = sorted([gauntlet, *specs])
    parse_openings(args.openings)
    if args.move_time is not None and args.move_time <= 0:
        raise ValueError("--move-time must be > 0 seconds")
    if args.plot:
        check_plot_path(args.plot)
    pairs_of_specs = pairings(specs, gauntlet)
    tasks = schedule(spec, pairs_of_specs, args.games, args.seed, args.openings, args.move_time)
    # The schedule's key leaves out --games: game i of a pairing is the same whatever the total, so asking
    # for more games of the same schedule extends it (only the missing games are played).
    key = run_key("run", str(spec), pairs_of_specs, args.seed, args.openings, args.move_time)
    identities = check_specs(spec, specs)
    task_key = TaskKeys(identities)
    by_key = {task_key(t): t for t in tasks}  # each task's game key: a game stored under any schedule is done
    with Store(args.db) as store:
        done = store.done(key)
        held = {k for k, t in by_key.items() if (t.pairing, t.game_index) in done} | (store.game_keys() & set(by_key))
        if (done or held) and not args.resume:
            raise ValueError(
                f"{args.db} already holds {max(len(done), len(held))} games of this schedule (same game, agents, "
                "seed and openings): pass --resume to finish or extend it, or another --seed for new games"
            )
        if args.resume and not done and not held:
            raise ValueError(f"--resume: {args.db} holds no games of this schedule (game {spec}, agents "
                             f"{' '.join(specs)}, seed {args.seed}, openings {args.openings}); "
                             f"{_stored_schedules(store)}; drop --resume to start it")  # fmt: skip
        tallies: dict[int, Tally] = defaultdict(Tally)  # pairing -> its first agent's results
        missing = sum(k not in held for k in by_key)
        ex = capped(ex, missing)
        with tqdm(total=missing, disable=args.no_progress, unit="game", leave=False) as bar:
            for task, record in play_scheduled(store, key, tasks, *ex, identities=identities):
                tallies[task.pairing].add(task.a_player, record.payoffs)
                bar.update(1)
                a, b = pairs_of_specs[task.pairing]
                bar.set_postfix_str(f"{a} {tallies[task.pairing].text()} {b}")
        store.flush()
        # This schedule's games, wherever stored (another schedule may have stored one first): seen as its tasks
        played = [
            dataclasses.replace(g, run=key, pairing=t.pairing, game_index=t.game_index, pair=t.pair)
            for g in store.games_by_key(set(by_key))
            for t in [by_key[g.game_key]]  # type: ignore[index]
        ]
        game = spec.make()
        match = game.cube.match_length if game.cube is not None else 0
        unit = f"{match}-point matches" if match else "games"
        print(f"{spec}: {len(pairs_of_specs)} pairings x {args.games} {unit}, seed {args.seed}, db {args.db}")
        print(format_pairings(pairs_of_specs, played, points=game.max_payoff > 1))
        print()
        table = ratings.fit(store, str(spec), anchor=_anchor(specs))
        print(ratings.format_table(table))
        if args.plot:
            ratings.plot_history(store, str(spec), args.plot, anchor=table.anchor)
            print(f"plot: {args.plot}")
    return 0


def _stored_schedules(store: Store) -> str:
    """'stored schedules: KEY (GAME: AGENTS, N games), ...' of the database, for the --resume error."""
    rows = store.schedules()
    if not rows:
        return "it holds no schedules"
    shown = "; ".join(f"{run} ({game}: {' '.join(agents)}, {n} games)" for run, game, agents, n in rows[:10])
    more = f"; and {len(rows) - 10} more" if len(rows) > 10 else ""
    return f"stored schedules: {shown}{more}"


def _anchor(specs: list[str]) -> str:
    return "random" if "random" in specs else specs[0]


def format_pairings(pairs_of_specs: list[tuple[str, str]], played: list, points: bool = False) -> str:
    """One line per pairing: W/D/L of the first agent, score, Elo difference ± margin, LOS.

    `points` (games whose payoffs are not just ±1, e.g. backgammon with gammons or the cube): also the
    first agent's points per game ± one standard error.
    """
    tallies: dict[int, Tally] = defaultdict(Tally)
    forfeits = 0
    for g in played:
        tallies[g.pairing].add_stored(g)
        forfeits += g.forfeit is not None
    width = max(10, *(len(x) for pair in pairs_of_specs for x in pair)) + 2
    lines = [f"{'agent A':<{width}}{'agent B':<{width}}result"]
    for p, (a, b) in enumerate(pairs_of_specs):
        t = tallies[p]
        line = HeadToHead(t.wins, t.draws, t.losses).summary() if t.wins + t.draws + t.losses else "no games"
        if points and t.payoffs:
            line += f"  {t.ppg()}"
        lines.append(f"{a:<{width}}{b:<{width}}{line}")
    if forfeits:
        lines.append(f"({forfeits} games ended by forfeit: illegal move, crash or time; see the DB's forfeit column)")
    return "\n".join(lines)


def run_sprt(args: argparse.Namespace) -> int:
    """Play colour-swapped pairs until the SPRT decides."""
    spec = resolve_game(args)
    ex = execution(args)
    args.agent_a, args.agent_b = str(canonical_spec(args.agent_a)), str(canonical_spec(args.agent_b))
    if args.agent_a == args.agent_b:
        raise ValueError(f"sprt needs two different agents (both are {args.agent_a})")
    if args.max_pairs < 1:
        raise ValueError("--max-pairs must be >= 1")
    ex = capped(ex, 2 * args.max_pairs)
    if not args.luck and (args.luck_agent is not None or args.ppg0 is not None or args.ppg1 is not None):
        raise ValueError("--luck-agent, --ppg0 and --ppg1 need --luck")
    if args.luck and not is_backgammon(str(spec)):
        raise ValueError(f"--luck is for backgammon; --game is {spec}")
    ppg0, ppg1 = (0.0 if args.ppg0 is None else args.ppg0), (0.1 if args.ppg1 is None else args.ppg1)
    test: SPRT | MeanSPRT = (MeanSPRT(ppg0, ppg1, args.alpha, args.beta) if args.luck
                             else SPRT(args.elo0, args.elo1, args.alpha, args.beta))  # fmt: skip
    mode, k = parse_openings(args.openings)
    identities = check_specs(spec, [args.agent_a, args.agent_b])
    game = spec.make()
    evaluator = make_evaluator(args.luck_agent or LUCK_AGENT, game) if args.luck else None
    hypotheses = ("luck", ppg0, ppg1) if args.luck else (args.elo0, args.elo1)
    key = run_key("sprt", str(spec), args.agent_a, args.agent_b, args.seed, args.openings, *hypotheses)
    what = (f"luck-adjusted ppg (luck by {args.luck_agent or LUCK_AGENT}): H0 ppg={ppg0:g}, H1 ppg={ppg1:g}"
            if args.luck else f"H0 elo={args.elo0:g}, H1 elo={args.elo1:g}")  # fmt: skip
    print(f"SPRT {args.agent_a} vs {args.agent_b} on {spec}: {what}, "
          f"alpha={args.alpha:g} beta={args.beta:g}; LLR bounds ({test.lower:.2f}, {test.upper:.2f})")  # fmt: skip

    def adjusted(task: Task, record: GameRecord) -> float:
        """A's luck-adjusted result of one game (points; a match: its payoff ±1, the MWC luck counted twice)."""
        assert evaluator is not None
        a = task.a_player
        luck = games_luck(evaluator, [(game, record.actions, len(record.opening))])[0]
        scale = 2.0 if game.cube is not None and game.cube.kind == "match" else 1.0
        return record.payoffs[a] - scale * (luck.luck[a] - luck.luck[1 - a])

    def tasks():
        for i in range(2 * args.max_pairs):
            yield make_task(game, spec, 0, i, args.agent_a, args.agent_b, args.seed, mode, k, args.move_time)

    halves: dict[int, float] = {}
    verdict = None
    with Store(args.db) as store, tqdm(disable=args.no_progress, unit="pair", leave=False) as bar:
        done = store.done(key)
        first = [make_task(game, spec, 0, i, args.agent_a, args.agent_b, args.seed, mode, k, None) for i in (0, 1)]
        if done or store.game_keys() & {TaskKeys(identities)(t) for t in first}:  # stored by this SPRT or an arena run
            raise ValueError(f"{args.db} already holds games of this SPRT (the same agents, game and seed); "
                             "use another --seed for a fresh test")  # fmt: skip
        results = play_scheduled(store, key, tasks(), *ex, identities=identities)
        try:
            for task, record in results:
                s = adjusted(task, record) if evaluator is not None else Tally().add(task.a_player, record.payoffs)
                if task.pair in halves:
                    test.add_pair(halves.pop(task.pair) + s if evaluator is None else (halves.pop(task.pair) + s) / 2)
                    bar.update(1)
                    counts = f"pairs {test.counts}" if isinstance(test, SPRT) else f"pairs {len(test.values)}"
                    bar.set_postfix_str(f"LLR {test.llr:+.2f} ({test.lower:.2f}, {test.upper:.2f}) {counts}")
                    verdict = test.verdict()
                    if verdict is not None:
                        break
                else:
                    halves[task.pair] = s
        finally:
            results.close()
    if isinstance(test, MeanSPRT):
        return _luck_verdict(args, test, verdict, ppg0, ppg1)
    n_pairs = sum(test.counts)
    print(f"pairs {n_pairs} (pentanomial 0/½/1/1½/2 = {'/'.join(map(str, test.counts))}), LLR {test.llr:+.3f}")
    if verdict == "H1":
        print(
            f"verdict: H1 accepted — {args.agent_a} is stronger than {args.agent_b} by about {args.elo1:g} Elo or more"
        )
    elif verdict == "H0":
        print(f"verdict: H0 accepted — {args.agent_a} is not {args.elo1:g} Elo stronger (about {args.elo0:g} or less)")
    else:
        print(f"verdict: undecided after {n_pairs} pairs (--max-pairs)")
    return 0


def _luck_verdict(args: argparse.Namespace, test: MeanSPRT, verdict: str | None, ppg0: float, ppg1: float) -> int:
    """Print a luck-adjusted SPRT's pairs, mean and verdict."""
    x = test.values
    n = len(x)
    mean = sum(x) / n if n else 0.0
    se = (sum((v - mean) ** 2 for v in x) / (n - 1) / n) ** 0.5 if n > 1 else float("nan")
    print(f"pairs {n}, luck-adjusted ppg {mean:+.3f} ± {se:.3f}, LLR {test.llr:+.3f}")
    if verdict == "H1":
        print(f"verdict: H1 accepted — {args.agent_a} wins about {ppg1:g} ppg or more against {args.agent_b}")
    elif verdict == "H0":
        print(f"verdict: H0 accepted — {args.agent_a} does not win {ppg1:g} ppg (about {ppg0:g} or less)")
    else:
        print(f"verdict: undecided after {n} pairs (--max-pairs)")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Write stored games: checkers as PDN (--pdn), backgammon matches and money sessions as gnubg .mat (--mat)."""
    if not Path(args.db).is_file():
        raise ValueError(f"no arena database at {args.db}")
    check_writable(args.pdn or args.mat, "--pdn" if args.pdn else "--mat")  # before the games are read
    if args.pdn:
        return _export_pdn(args)
    return _export_mat(args)


def _selected(store: Store, game_name: str | None, game_id: int | None) -> list:
    if game_id is not None:
        g = store.game(game_id)
        if g is None:
            raise ValueError(f"no stored game with id {game_id} in the database")
        return [g]
    return store.games(game=game_name)


def _export_pdn(args: argparse.Namespace) -> int:
    spec: GameSpec = args.game or GameSpec.parse("checkers")
    game = spec.make()
    if game.record_format != "pdn":
        raise ValueError(f"--pdn export is for checkers; {spec} has no PDN format")
    with Store(args.db, readonly=True) as store:
        stored = [g for g in _selected(store, str(spec), args.game_id) if g.game == str(spec)]
    if not stored:
        raise ValueError(f"{args.db} has no {spec} games")
    export_records(game, stored, args.pdn)
    print(f"wrote {len(stored)} {spec} games to {args.pdn}")
    return 0


def _export_mat(args: argparse.Namespace) -> int:

    with Store(args.db, readonly=True) as store:
        if args.game_id is not None:
            stored = _selected(store, None, args.game_id)
        else:
            names = (
                [str(args.game)] if args.game else [n for n in store.game_names() if n.split(",")[0] == "backgammon"]
            )
            stored = [g for n in names for g in store.games(game=n)]
    if not stored:
        where = args.game or "backgammon"
        raise ValueError(f"{args.db} has no {where} games to export as .mat")
    sessions = mat_sessions(stored)
    written = write_sessions(sessions, args.mat)
    for path, session in zip(written, sessions, strict=True):
        print(f"wrote {path}: {session.description}")
    return 0
