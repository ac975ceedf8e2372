"""AlphaZero ablations at equal CPU time: each variant trained from scratch to the same CPU budget, then rated.

    .venv/bin/python benchmarks/alphazero_ablation.py --out runs/ablation --budget 1800          # every variant
    .venv/bin/python benchmarks/alphazero_ablation.py --out runs/ablation --budget 1800 --only baseline gumbel
    .venv/bin/python benchmarks/alphazero_ablation.py --out runs/ablation --budget 1800 --rate-only

A variant is the game's config (configs/alphazero-checkers.toml) with a few `--set` fields changed
(VARIANTS below). Each one trains in OUT/VARIANT until the run's CPU seconds (metrics.jsonl `cpu_s`:
the trainer and its workers, so other jobs on the machine do not count) reach --budget; a run that
is cut off resumes where it stopped. Every final network then plays the same fixed opponents in
one arena database (OUT/arena.sqlite, colour-swapped pairs over the config's openings), and one
Bradley-Terry fit rates them all: the table's Elo gains are against the baseline variant at the
same budget, with the fit's 95 % intervals. The arena games resume: a rerun plays only the missing ones.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from training.alphazero.config import load_config
from training.alphazero.loop import train_run
from training.run import RunFolder

# variant -> --set fields over the config (each a technique switched off, on, or resized)
VARIANTS: dict[str, list[str]] = {
    "baseline": [],
    "gumbel": ["mcts.root_selection=gumbel", "mcts.gumbel_k=16"],
    "no-playout-cap": ["mcts.fast_sims=0", "mcts.full_search_prob=1.0"],
    "forced-playouts": ["mcts.forced_playouts=2"],
    "fpu-reduction": ['mcts.fpu="parent"', "mcts.fpu_reduction=0.2"],
    "global-pool": ["net.global_pool=2"],
    "net-64x4": ["net.channels=64"],
    "no-opening-starts": ["selfplay.opening_starts=0.0"],
    "no-value-mix": ["selfplay.value_target_mix=0.0"],
    "net-16x4": ["net.channels=16"],
    "fp32": ["selfplay.precision=fp32"],
}


def last_row(run: Path) -> dict:
    """The run's last metrics row (RunFolder skips a row a kill cut short), {} before the first."""
    rows = RunFolder(run, width=4).read_metrics()
    return rows[-1] if rows else {}


def cpu_seconds(run: Path) -> float:
    """The run's CPU seconds at its last finished iteration (0 before the first)."""
    return float(last_row(run).get("cpu_s", 0.0))


def train_to_budget(config: str, sets: list[str], run: Path, budget: float, progress: bool) -> int:
    """Train (or resume) `run` one iteration at a time until its CPU seconds reach `budget`; its last iteration."""
    iteration = 0
    while True:
        done = (run / "latest.pt").is_file()
        if done and cpu_seconds(run) >= budget:
            break
        if done:
            iteration = int(last_row(run)["iteration"])
        cfg = load_config(config, [*sets, f"iterations={iteration + 1}", "eval.games=0", "eval.best_games=0"])
        train_run(cfg, run, resume=done, progress=progress)
        print(f"{run.name}: iteration {iteration + 1}, {cpu_seconds(run):.0f} of {budget:.0f} CPU s", flush=True)
    return int(last_row(run)["iteration"])


def main() -> int:
    """Train the variants, play them against the opponents, print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="configs/alphazero-checkers.toml")
    p.add_argument("--out", required=True, help="folder of the variants' runs and the arena database")
    p.add_argument("--budget", type=float, required=True, help="CPU seconds of training per variant")
    p.add_argument("--only", nargs="*", help=f"variants to run (default all: {', '.join(VARIANTS)})")
    p.add_argument("--opponents", nargs="*", default=["alphabeta:depth=2", "alphabeta:depth=4"])
    p.add_argument("--games", type=int, default=48, help="games per variant and opponent (default 48)")
    p.add_argument("--sims", type=int, default=64, help="simulations of the rated networks (default 64)")
    p.add_argument("--workers", type=int, default=2, help="arena worker processes (default 2)")
    p.add_argument("--seed", type=int, default=7, help="arena seed (default 7)")
    p.add_argument("--rate-only", action="store_true", help="no training: rate the runs already there")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args()
    names = args.only or list(VARIANTS)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        p.error(f"unknown variant(s) {', '.join(unknown)}; known: {', '.join(VARIANTS)}")
    out = Path(args.out)
    game = load_config(args.config).game
    finals = {}
    for name in names:
        run = out / name
        if not args.rate_only:
            train_to_budget(args.config, VARIANTS[name], run, args.budget, not args.no_progress)
        if not (run / "latest.pt").is_file():
            print(f"{name}: not trained yet (no {run / 'latest.pt'})", file=sys.stderr)
            continue
        last = int(last_row(run)["iteration"])
        finals[name] = (run / "checkpoints" / f"iter-{last:04d}.pt", last, cpu_seconds(run))
    db = out / "arena.sqlite"
    cli = [sys.executable, "-m", "selfplay"]
    for ckpt, _, _ in finals.values():
        subprocess.run(
            [*cli, "arena", "--game", game, "--gauntlet", f"az:{ckpt},sims={args.sims}", "--agents", *args.opponents,
             "--games", str(args.games), "--workers", str(args.workers), "--seed", str(args.seed), "--db", str(db),
             "--resume", *(["--no-progress"] if args.no_progress else [])],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
    from selfplay.arena import ratings
    from selfplay.arena.store import Store

    with Store(db) as store:
        table = ratings.fit(store, game, anchor=args.opponents[0])
    elo = {r.agent.split("#")[0]: (r.elo, r.ci95) for r in table.ratings}
    base = elo.get(f"az:{finals['baseline'][0]},sims={args.sims}", (0.0, 0.0))[0] if "baseline" in finals else 0.0
    print(f"| variant | changes | iterations | CPU s | Elo (vs {args.opponents[0]} = 0) | vs baseline |")
    print("|---|---|---:|---:|---:|---:|")
    for name, (ckpt, last, cpu) in finals.items():
        e, ci = elo.get(f"az:{ckpt},sims={args.sims}", (float("nan"), float("nan")))
        changes = ", ".join(f"`{s}`" for s in VARIANTS[name]) or "the config"
        print(f"| {name} | {changes} | {last} | {cpu:.0f} | {e:.0f} ± {ci:.0f} | {e - base:+.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
