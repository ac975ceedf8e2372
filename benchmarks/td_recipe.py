"""Train `td:builtin`'s recipe from scratch in one run folder, in resumable chunks, and draw its learning curve.

    .venv/bin/python benchmarks/td_recipe.py --out /work/runs/recipe --until 100000   # a chunk: train to 100,000 games
    .venv/bin/python benchmarks/td_recipe.py --out /work/runs/recipe                  # the rest, to the final matches
    .venv/bin/python benchmarks/td_recipe.py --out /work/runs/recipe --plot-only --plot docs/img/td-backgammon-recipe.png

The recipe (configs/td-backgammon-recipe.toml, or --recipe FILE) names the game, the training config, --set
overrides and phases: each phase resumes the run to its game count with its own overrides (and every earlier
phase's). Then the distillation (benchmarks/td_distill.py: one process per seed makes targets from the last
checkpoint's self-play side by side, then one fit), the export with the play defaults (RUN/td-recipe.pt), and
the final matches of the distilled network at 0-ply against the in-run opponents (RUN/final.sqlite).

Every step is skipped when its output exists, so a stopped run goes on where it stopped (training from its last
checkpoint: at most eval_every games are played again). RUN/recipe.json holds each step's CPU seconds (its
process tree), wall seconds and finish time; the training's CPU is the run's own `cpu_s`. The plot (RUN/recipe.png
unless --plot) draws win share and points per game against each in-run opponent by games played, the CPU spent
so far, and the final matches as points at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sqlite3
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
BUDGET_CORE_HOURS = 24.0  # issue 18: 12 hours of this 2-core machine


class RecipeError(ValueError):
    """A recipe file that does not read as one."""


def load_recipe(path: Path) -> dict[str, Any]:
    """The recipe's TOML, checked for the keys the steps read."""
    try:
        recipe = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise RecipeError(f"{path}: not a readable TOML recipe ({e})") from e
    phases = recipe.get("phase")
    if not isinstance(recipe.get("game"), str) or not phases or not isinstance(phases, list):
        raise RecipeError(f'{path}: needs game = "NAME,options" and at least one [[phase]] with games = N')
    ends = [p.get("games") for p in phases]
    if not all(isinstance(g, int) and g > 0 for g in ends) or ends != sorted(set(ends)):
        raise RecipeError(f"{path}: phase game counts {ends} must be positive and increasing")
    for key in ("distill", "export", "final"):
        if not isinstance(recipe.get(key), dict):
            raise RecipeError(f"{path}: needs a [{key}] table")
    return recipe


def games_done(run: Path) -> int:
    """Self-play games in the run's last checkpoint (0 before the first)."""
    from training import checkpoints
    from training.td import KIND

    latest = run / "latest.pt"
    return int(checkpoints.load(latest, kind=KIND)["step"]) if latest.exists() else 0


def phase_command(recipe: dict[str, Any], run: Path, k: int, end: int, resume: bool) -> list[str]:
    """`selfplay train td` to `end` games with phase k's overrides (and every earlier phase's, so a resume in any
    phase runs under the same settings)."""
    cmd = [sys.executable, "-m", "selfplay", "train", "td", "--game", recipe["game"], "--out", str(run)]
    cmd += ["--games", str(end), "--no-progress"]
    if resume:
        cmd.append("--resume")
    elif recipe.get("config"):
        cmd += ["--config", str(ROOT / recipe["config"])]
    sets = list(recipe.get("set", []))
    for phase in recipe["phase"][: k + 1]:
        sets += phase.get("set", [])
    for s in sets:
        cmd += ["--set", s]
    return cmd


class Steps:
    """RUN/recipe.json: each finished step's CPU and wall seconds, written atomically."""

    def __init__(self, run: Path) -> None:
        self.path = run / "recipe.json"
        self.rows: dict[str, Any] = json.loads(self.path.read_text()) if self.path.exists() else {}

    def run(self, name: str, commands: list[list[str]]) -> None:
        """Run the commands side by side; record the step when all succeed, else exit with the failing one's code."""
        cpu0, t0 = _children_cpu(), time.perf_counter()
        print(f"[{name}] " + " & ".join(" ".join(c[1:]) for c in commands), flush=True)
        procs = [subprocess.Popen(c, cwd=ROOT, env=_env()) for c in commands]
        codes = [p.wait() for p in procs]
        if any(codes):
            sys.exit(f"td_recipe: step {name} failed (exit codes {codes}); fix it and run again to go on")
        self.record(name, cpu_s=_children_cpu() - cpu0, wall_s=time.perf_counter() - t0)

    def record(self, name: str, **values: float) -> None:
        """Add to step `name`'s totals (a resumed step adds its chunks) and write the file."""
        row = self.rows.setdefault(name, {})
        for k, v in values.items():
            row[k] = round(row.get(k, 0.0) + v, 2)
        row["finished"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.rows, indent=1) + "\n")
        tmp.replace(self.path)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _env() -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
    }


def train(recipe: dict[str, Any], run: Path, steps: Steps, until: int | None) -> bool:
    """Play each phase to its game count (at most `until` in all); True when every phase is done."""
    for k, phase in enumerate(recipe["phase"]):
        end = phase["games"] if until is None else min(phase["games"], until)
        done = games_done(run)
        if done < end:
            steps.run(f"train-{k + 1}", [phase_command(recipe, run, k, end, resume=(run / "latest.pt").exists())])
        if until is not None and until < phase["games"]:
            return False
    return True


def last_checkpoint(recipe: dict[str, Any], run: Path) -> Path:
    """The checkpoint at the last phase's end."""
    return run / "checkpoints" / f"iter-{recipe['phase'][-1]['games']:08d}.pt"


def distill(recipe: dict[str, Any], run: Path, steps: Steps) -> Path:
    """Targets (one process per seed, side by side), then the fit; the fitted network's path."""
    spec, folder = recipe["distill"], run / "distill"
    folder.mkdir(exist_ok=True)
    script, init, extra = (
        str(ROOT / "benchmarks" / "td_distill.py"),
        str(last_checkpoint(recipe, run)),
        spec.get("args", []),
    )
    targets = [folder / f"targets-s{seed}.npz" for seed in spec["seeds"]]
    missing = [(seed, t) for seed, t in zip(spec["seeds"], targets, strict=True) if not t.exists()]
    if missing:
        steps.run("targets", [
            [sys.executable, script, "--init", init, "--positions",
             str(spec["positions"]), "--seed", str(seed), "--targets-only", "--save-targets", str(t), *extra]
            for seed, t in missing
        ])  # fmt: skip
    alpha, epochs = spec["fit"].split(":")
    fitted = folder / f"distilled-a{float(alpha):g}-e{int(epochs)}.pt"
    if not fitted.exists():
        steps.run("fit", [[sys.executable, script, "--init", init, "--out", str(folder / "distilled.pt"),
                           "--load-targets", *map(str, targets), "--fits", spec["fit"], *extra]])  # fmt: skip
    return fitted


def export(recipe: dict[str, Any], run: Path, fitted: Path) -> Path:
    """RUN/td-recipe.pt: the fitted network with the recipe's play defaults."""
    from games.spec import make_game
    from training.td.checkpoint import export_network

    dest = run / "td-recipe.pt"
    if not dest.exists():
        export_network(fitted, dest, make_game(recipe["game"]), recipe["export"].get("play_defaults", ""))
    return dest


def final(recipe: dict[str, Any], run: Path, steps: Steps, network: Path, workers: int) -> dict[str, Any]:
    """The network at 0-ply against each in-run opponent; {opponent: {games, win, ppg}} (RUN/final.json)."""
    out = run / "final.json"
    if out.exists():
        return json.loads(out.read_text())
    spec, db = recipe["final"], run / "final.sqlite"
    agent = f"td:{network},ply=0"
    cmd = [sys.executable, "-m", "selfplay", "arena", "--game", recipe["game"].split(",")[0], "--gauntlet", agent,
           "--agents", *spec["opponents"], "--games", str(spec["games"]), "--db", str(db), "--no-progress",
           "--workers", str(workers)]  # fmt: skip
    steps.run("final", [cmd + (["--resume"] if db.exists() else [])])
    results = match_results(db, spec["opponents"])
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(results, indent=1) + "\n")
    tmp.replace(out)
    return results


def match_results(db: Path, opponents: list[str]) -> dict[str, Any]:
    """{opponent: {games, win, ppg}} of the gauntlet's agent against each opponent, from the arena's games table."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        results = {}
        for opp in opponents:
            n, wins, points = con.execute(
                "select count(*), sum((case when agent0 = ? then payoff1 else payoff0 end) > 0),"
                " sum(case when agent0 = ? then payoff1 else payoff0 end) from games where agent0 = ? or agent1 = ?",
                (opp, opp, opp, opp),
            ).fetchone()
            results[opp] = {"games": n, "win": (wins or 0) / max(n, 1), "ppg": (points or 0.0) / max(n, 1)}
        return results
    finally:
        con.close()


def plot(recipe: dict[str, Any], run: Path, dest: Path) -> Path | None:
    """Win share and ppg against each in-run opponent by games played; the final matches as stars at the end."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from training.td.loop import label

    metrics = run / "metrics.jsonl"
    rows = [json.loads(line) for line in metrics.read_text().splitlines() if line.strip()] if metrics.exists() else []
    rows = [r for r in rows if "score" in r]
    if not rows:
        return None
    finals = json.loads((run / "final.json").read_text()) if (run / "final.json").exists() else {}
    steps = json.loads((run / "recipe.json").read_text()) if (run / "recipe.json").exists() else {}
    extra_cpu = sum(v.get("cpu_s", 0.0) for k, v in steps.items() if k in ("targets", "fit"))
    fig, (ax_win, ax_ppg) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    x = [r["games"] for r in rows]
    for opp in recipe["final"]["opponents"]:
        key = label(opp)
        if f"{key}_score" not in rows[-1]:
            continue
        (line,) = ax_win.plot(x, [100 * r.get(f"{key}_win", float("nan")) for r in rows], marker="o", ms=3, label=opp)
        ax_ppg.plot(x, [r.get(f"{key}_ppg", float("nan")) for r in rows], marker="o", ms=3, color=line.get_color())
        if opp in finals:
            ax_win.plot([x[-1]], [100 * finals[opp]["win"]], "*", ms=12, color=line.get_color())
            ax_ppg.plot([x[-1]], [finals[opp]["ppg"]], "*", ms=12, color=line.get_color())
    ax_win.axhline(50, color="grey", lw=0.5)
    ax_ppg.axhline(0, color="grey", lw=0.5)
    ax_win.set_ylabel("win %, 0-ply")
    ax_ppg.set_ylabel("points per game, 0-ply")
    ax_ppg.set_xlabel("self-play games")
    core_h = (rows[-1].get("cpu_s", 0.0) + extra_cpu) / 3600
    stars = ", star: distilled" if finals else ""
    ax_win.set_title(f"{run.name}: {recipe['game']}, {core_h:.1f} of {BUDGET_CORE_HOURS:g} core-hours{stars}")
    ax_win.legend(loc="lower right")
    for ax in (ax_win, ax_ppg):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(dest)
    return dest


def main() -> None:
    """Run the recipe's steps that are not done yet (training at most to --until games), then draw the curve."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="the run folder")
    p.add_argument("--recipe", default=str(ROOT / "configs" / "td-backgammon-recipe.toml"))
    p.add_argument("--until", type=int, default=None, help="train to at most this many games in all, then stop")
    p.add_argument("--workers", type=int, default=2, help="arena workers for the final matches")
    p.add_argument("--plot", default=None, help="PNG of the curve (default RUN/recipe.png)")
    p.add_argument("--plot-only", action="store_true", help="draw the curve from what the run has, run nothing")
    args = p.parse_args()
    if args.until is not None and args.until < 1:
        p.error(f"--until {args.until}: give a positive game count")
    try:
        recipe = load_recipe(Path(args.recipe))
    except RecipeError as e:
        p.error(str(e))
    run = Path(args.out).resolve()  # the steps run from the repository root
    if not args.plot_only:
        run.mkdir(parents=True, exist_ok=True)
        steps = Steps(run)
        if train(recipe, run, steps, args.until):
            fitted = distill(recipe, run, steps)
            network = export(recipe, run, fitted)
            for opp, r in final(recipe, run, steps, network, args.workers).items():
                print(
                    f"distilled, 0-ply, against {opp}: {r['win']:.1%} wins, {r['ppg']:+.3f} ppg over {r['games']} games"
                )
            print(f"td:{network} plays as td:builtin would with this network")
        else:
            print(f"trained to {games_done(run)} games; run again (without --until, or a larger one) to go on")
    drawn = plot(recipe, run, Path(args.plot) if args.plot else run / "recipe.png")
    print(f"curve: {drawn}" if drawn else "no evaluated checkpoint yet: no curve")


if __name__ == "__main__":
    main()
