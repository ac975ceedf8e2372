"""The recipe that made `td:builtin`, as one resumable run: TD(λ) phases, the 1-ply distillation, the export, the
final matches, and the learning curve.

    selfplay train td --config configs/td-backgammon-recipe.toml --out RUN               # every step, from scratch
    selfplay train td --config configs/td-backgammon-recipe.toml --out RUN --games 100000  # a chunk: train to 100,000
    selfplay train td --config configs/td-backgammon-recipe.toml --out RUN --resume [--games N]   # go on
    selfplay train td --config configs/td-backgammon-recipe.toml --out RUN --plot-only --plot CURVE.png

A recipe is a TOML file with [[phase]] tables (`is_recipe`); configs/td-backgammon-recipe.toml is td:builtin's:

    game = "backgammon,features=extended"  # the game every step plays
    config = "td-backgammon.toml"          # the first phase's TDConfig file, relative to the recipe's folder
    set = ["seed=41", "workers=2"]         # TDConfig overrides of every phase (as `--set`)
    budget_core_hours = 24                 # optional: the curve's title sets the CPU spent against it
    [[phase]] games = N, set = [...]       # each phase trains to N games with its overrides and every earlier one's
    [distill] positions = P, seeds = [S, ...], fit = "ALPHA:EPOCHS", and `selfplay train td-distill`'s options
              (candidates, within, centred, optimizer, batch, holdout, fit_seed, exact; `DistillSpec`)
    [export]  play_defaults = "ply=2,..."  # the td agent options the product plays with by default
    [final]   opponents = [...], games = N, workers = 2   # the product at 0-ply against each, in one arena

`run_recipe` does the steps in order, each skipped when its output exists, so a stopped run goes on where it
stopped (the training from its last checkpoint: at most eval_every games are played again):

    train-K  `train_phase`: phase K resumes the run to its game count (RUN/latest.pt, checkpoints/, metrics.jsonl)
    targets  `make_targets_step`: RUN/distill/targets-sS.npz, one worker process per seed side by side (one seed:
             in this process), from the last phase's checkpoint (`training.td.distill.make_targets`)
    fit      `fit_step`: RUN/distill/distilled-aA-eE.pt, one fit of the joined targets (`fit_targets`)
    export   `export_step`: RUN/td-recipe.pt, the product: the fitted network with the play defaults
             (`td:RUN/td-recipe.pt` plays as td:builtin would with this network)
    final    `final_step`: RUN/final.sqlite and RUN/final.json, {opponent: {games, win, ppg}}

RUN/recipe.json holds each step's CPU seconds (this process and its workers), wall seconds and finish time (a
resumed step adds its chunks); RUN/recipe.toml is a copy of the recipe the run follows (a record: a resume names
the recipe with --config again, and a plain `selfplay train td --resume` of the folder goes on as a TD(λ) run). `plot` draws RUN/recipe.png: win
share and points per game against each in-run opponent by games played, the CPU spent so far, and the final
matches as stars at the end. The in-run evaluations and the final matches are the arena's, which this layer does
not import: the caller (selfplay/trainers/td.py) hands them in as `evaluator_for` and `play_matches`.
Each phase runs exactly as `selfplay train td --games N [--resume] --set ...` would: the same seeds give the
same games and weights.
"""

from __future__ import annotations

import json
import sqlite3
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from games import Game
from games.spec import make_game
from training import checkpoints
from training.config import load_toml, resolve
from training.evaluation import Evaluator
from training.parallel import prepare_backend
from training.processes import spawn_pool
from training.run import RunFolder, atomic_write, process_cpu_seconds
from training.td.checkpoint import KIND, export_network, load_checkpoint
from training.td.config import TDConfig
from training.td.distill import (
    OPTIMIZERS,
    fit_path,
    fit_targets,
    load_targets,
    make_targets,
    network_game,
    parse_fits,
    save_targets,
)
from training.td.loop import Progress, label, train
from training.threads import single_threaded

RECIPE = "recipe.toml"  # the run's copy of its recipe
STEPS = "recipe.json"  # each step's CPU and wall seconds
PRODUCT = "td-recipe.pt"  # the exported network
CURVE = "recipe.png"

EvaluatorFor = Callable[[Game, TDConfig, Path], Evaluator]  # the in-run arena evaluator of a phase
PlayMatches = Callable[[str, str, list[str], int, Path, int, bool], None]  # (game, agent, opponents, games, db,
#                                                                            workers, resume): a gauntlet into db


class RecipeError(ValueError):
    """A recipe file that does not read as one (one line, naming the file)."""


@dataclass(frozen=True)
class Phase:
    games: int  # train to this many games in all
    set: tuple[str, ...] = ()  # its TDConfig overrides (on top of every earlier phase's)


@dataclass(frozen=True)
class DistillSpec:
    """The [distill] table: `selfplay train td-distill`'s options, with its defaults."""

    positions: int
    seeds: tuple[int, ...]  # one targets file (and worker process) per seed
    fit: str  # "ALPHA:EPOCHS", one fit
    candidates: int = 1
    within: float = 0.0
    centred: bool = False
    optimizer: str = "sgd"
    batch: int = 32
    holdout: float = 0.05
    fit_seed: int = 0
    exact: bool = True


@dataclass(frozen=True)
class Recipe:
    path: Path
    text: str
    game: str
    config: Path | None  # the first phase's TDConfig file
    set: tuple[str, ...]
    phases: tuple[Phase, ...]
    distill: DistillSpec
    play_defaults: str
    opponents: tuple[str, ...]  # of the final matches
    final_games: int
    final_workers: int = 2
    budget_core_hours: float | None = None


def is_recipe(path: str | Path) -> bool:
    """Whether a TOML file is meant as a recipe (it has [[phase]], [distill], [export] or [final] tables) rather
    than a TDConfig file; `load_recipe` then says what it lacks."""
    try:
        return bool({"phase", "distill", "export", "final"} & set(load_toml(path)))
    except (OSError, ValueError):
        return False


def load_recipe(path: str | Path) -> Recipe:
    """The recipe in `path`, checked for everything the steps read (RecipeError, one line)."""
    path = Path(path)
    try:
        text = path.read_text()
        raw = tomllib.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise RecipeError(f"{path}: not a readable TOML recipe ({e})") from None
    phases = raw.get("phase")
    if not isinstance(raw.get("game"), str) or not phases or not isinstance(phases, list):
        raise RecipeError(f'{path}: needs game = "NAME,options" and at least one [[phase]] with games = N')
    ends = [p.get("games") for p in phases]
    if not all(isinstance(g, int) and g > 0 for g in ends) or ends != sorted(set(ends)):
        raise RecipeError(f"{path}: phase game counts {ends} must be positive and increasing")
    for key in ("distill", "export", "final"):
        if not isinstance(raw.get(key), dict):
            raise RecipeError(f"{path}: needs a [{key}] table")
    known = {f.name for f in fields(DistillSpec)}
    unknown = sorted(set(raw["distill"]) - known)
    if unknown:
        raise RecipeError(f"{path}: unknown [distill] keys {unknown}; known: {', '.join(sorted(known))}")
    try:
        distill = DistillSpec(**{**raw["distill"], "seeds": tuple(raw["distill"]["seeds"])})
    except (KeyError, TypeError) as e:
        raise RecipeError(
            f"{path}: [distill] needs positions, seeds = [S, ...] and fit = 'ALPHA:EPOCHS' ({e})"
        ) from None
    fits = parse_fits(str(distill.fit))
    if fits is None or len(fits) != 1 or not distill.seeds or distill.optimizer not in OPTIMIZERS:
        raise RecipeError(
            f"{path}: [distill] fit = {distill.fit!r} must be one ALPHA:EPOCHS, seeds non-empty, "
            f"optimizer one of {', '.join(OPTIMIZERS)}"
        )
    final = raw["final"]
    if not isinstance(final.get("opponents"), list) or not isinstance(final.get("games"), int):
        raise RecipeError(f"{path}: [final] needs opponents = [SPEC, ...] and games = N")
    return Recipe(
        path=path, text=text, game=raw["game"],
        config=(path.parent / raw["config"]) if raw.get("config") else None,
        set=tuple(raw.get("set", [])),
        phases=tuple(Phase(p["games"], tuple(p.get("set", []))) for p in phases),
        distill=distill, play_defaults=raw["export"].get("play_defaults", ""),
        opponents=tuple(final["opponents"]), final_games=final["games"], final_workers=int(final.get("workers", 2)),
        budget_core_hours=raw.get("budget_core_hours"),
    )  # fmt: skip


def run_recipe(
    recipe: Recipe, run: str | Path, *, resume: bool, evaluator_for: EvaluatorFor, play_matches: PlayMatches,
    until: int | None = None, sets: Sequence[str] = (), progress: Progress | None = None,
    log: Callable[[str], None] = print,
) -> Path | None:  # fmt: skip
    """Run the recipe's steps that are not done yet (the training to at most `until` games; `sets`: more TDConfig
    overrides for every phase). Returns the product's path, or None when the training stopped at `until`.

    `resume` as for every learner: a new run refuses a folder that holds one, a resume needs RUN/latest.pt."""
    run = Path(run)
    RunFolder(run).check(resume)
    run.mkdir(parents=True, exist_ok=True)
    atomic_write(run / RECIPE, recipe.text)
    steps = Steps(run, log)
    if not train_phases(recipe, run, steps, until, sets, evaluator_for, progress):
        return None
    targets = make_targets_step(recipe, run, steps)
    fitted = fit_step(recipe, run, steps, targets)
    network = export_step(recipe, run, fitted)
    for opp, r in final_step(recipe, run, steps, network, play_matches).items():
        log(f"distilled, 0-ply, against {opp}: {r['win']:.1%} wins, {r['ppg']:+.3f} ppg over {r['games']} games")
    return network


class Steps:
    """RUN/recipe.json: each finished step's CPU and wall seconds, written atomically."""

    def __init__(self, run: Path, log: Callable[[str], None] = print) -> None:
        self.path = run / STEPS
        self.log = log
        self.rows: dict[str, Any] = json.loads(self.path.read_text()) if self.path.exists() else {}

    def run(self, name: str, what: str, step: Callable[[], Any]) -> Any:
        """Run one step; record it when it returns (an exception leaves it unrecorded, to be run again)."""
        cpu0, t0 = process_cpu_seconds(), time.perf_counter()
        self.log(f"[{name}] {what}")
        result = step()
        self.record(name, cpu_s=process_cpu_seconds() - cpu0, wall_s=time.perf_counter() - t0)
        return result

    def record(self, name: str, **values: float) -> None:
        """Add to step `name`'s totals (a resumed step adds its chunks) and write the file."""
        row = self.rows.setdefault(name, {})
        for k, v in values.items():
            row[k] = round(row.get(k, 0.0) + v, 2)
        row["finished"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        atomic_write(self.path, json.dumps(self.rows, indent=1) + "\n")


def games_done(run: str | Path) -> int:
    """Self-play games in the run's last checkpoint (0 before the first)."""
    latest = Path(run) / "latest.pt"
    return int(checkpoints.load(latest, kind=KIND)["step"]) if latest.exists() else 0


# -- the TD(λ) phases ---------------------------------------------------------------------------------------------


def train_phases(
    recipe: Recipe, run: Path, steps: Steps, until: int | None, sets: Sequence[str], evaluator_for: EvaluatorFor,
    progress: Progress | None,
) -> bool:  # fmt: skip
    """Play each phase to its game count (at most `until` in all); True when every phase is done."""
    for k, phase in enumerate(recipe.phases):
        end = phase.games if until is None else min(phase.games, until)
        if games_done(run) < end:
            overrides = phase_sets(recipe, k, sets)
            steps.run(f"train-{k + 1}", f"to {end} games: --set {' --set '.join(overrides)}",
                      lambda k=k, end=end: train_phase(recipe, run, k, end, sets, evaluator_for, progress))  # fmt: skip
        if until is not None and until < phase.games:
            return False
    return True


def phase_sets(recipe: Recipe, k: int, sets: Sequence[str] = ()) -> list[str]:
    """Phase k's overrides: the recipe's, every phase's up to k (so a resume in any phase runs under the same
    settings), then `sets`."""
    return [*recipe.set, *(s for phase in recipe.phases[: k + 1] for s in phase.set), *sets]


def phase_config(recipe: Recipe, run: Path, k: int, end: int, resume: bool, sets: Sequence[str] = ()) -> TDConfig:
    """Phase k's TDConfig to `end` games, resolved as `selfplay train td` resolves it: defaults < the run's saved
    config (a resume) or else the recipe's config file < games = end < the phase's overrides."""
    saved = run / "config.toml"
    if resume:
        layers = [load_toml(saved)] if saved.is_file() else []
    else:
        layers = [load_toml(recipe.config)] if recipe.config else []
    cfg = TDConfig.from_dict(resolve(TDConfig, layers, {"games": end}, phase_sets(recipe, k, sets)))
    cfg.check()
    return cfg


def train_phase(
    recipe: Recipe, run: Path, k: int, end: int, sets: Sequence[str], evaluator_for: EvaluatorFor,
    progress: Progress | None,
) -> dict[str, Any]:  # fmt: skip
    """Train (or resume) the run to `end` games under phase k's config; the last metrics row."""
    game = make_game(recipe.game)
    resume = (run / "latest.pt").exists()
    cfg = phase_config(recipe, run, k, end, resume, sets)
    prepare_backend(cfg.backend, cfg.ray_address or None)
    if resume:
        latest = checkpoints.load(run / "latest.pt", kind=KIND, game=game.name)
        if dict(latest.get("game_options") or {}) != dict(game.options):
            raise ValueError(f"the run in {run} is for {game.name} with options {latest.get('game_options')}, "
                             f"not the recipe's game {recipe.game}")  # fmt: skip
    return train(game, cfg, run, resume=resume, evaluate=evaluator_for(game, cfg, run), progress=progress)


def last_checkpoint(recipe: Recipe, run: Path) -> Path:
    """The checkpoint at the last phase's end: where the distillation starts."""
    return run / "checkpoints" / f"iter-{recipe.phases[-1].games:08d}.pt"


# -- the distillation, the export ---------------------------------------------------------------------------------


def make_targets_step(recipe: Recipe, run: Path, steps: Steps) -> list[Path]:
    """RUN/distill/targets-sS.npz of every seed, the missing ones made side by side (one process each)."""
    spec, folder, init = recipe.distill, run / "distill", last_checkpoint(recipe, run)
    folder.mkdir(exist_ok=True)
    targets = [folder / f"targets-s{seed}.npz" for seed in spec.seeds]
    missing = [(seed, t) for seed, t in zip(spec.seeds, targets, strict=True) if not t.exists()]
    if missing:
        jobs = [
            (str(init), spec.positions, seed, spec.exact, spec.candidates, spec.within, str(t)) for seed, t in missing
        ]
        what = f"{spec.positions} positions from {init.name}, seeds {', '.join(str(s) for s, _ in missing)}"
        steps.run("targets", what, lambda: _side_by_side(targets_job, jobs))
    return targets


def targets_job(init: str, positions: int, seed: int, exact: bool, candidates: int, within: float, dest: str) -> str:
    """One seed's targets from the network `init`, written to `dest` (a worker process's job)."""
    game = network_game(init)
    net, head, _, _ = load_checkpoint(init, game)
    save_targets(dest, make_targets(game, net, head, positions, seed, exact, candidates, within))
    return dest


def _side_by_side(job: Callable[..., Any], args: list[tuple[Any, ...]]) -> list[Any]:
    """`job(*a)` for each `a`, one single-threaded worker process each, all at once (one job: in this process)."""
    if len(args) == 1:
        single_threaded()
        return [job(*args[0])]
    pool = spawn_pool(len(args), initializer=single_threaded)
    try:
        return pool.starmap(job, args)
    finally:
        pool.close()
        pool.join()


def fit_step(recipe: Recipe, run: Path, steps: Steps, targets: list[Path]) -> Path:
    """RUN/distill/distilled-aA-eE.pt: the last phase's checkpoint fitted to the joined targets."""
    spec, init = recipe.distill, last_checkpoint(recipe, run)
    ((alpha, epochs),) = parse_fits(spec.fit) or []
    out = run / "distill" / "distilled.pt"
    fitted = fit_path(out, alpha, epochs)
    if not fitted.exists():

        def fit_saved() -> None:
            game = network_game(init)
            net, head, _, _ = load_checkpoint(init, game)
            joined = load_targets(targets, net.sizes[0], head.n)
            steps.log(f"{len(joined.x)} positions loaded")
            fit_targets(init, game, joined, [(alpha, epochs)], out, spec.fit_seed, spec.holdout, spec.centred,
                        spec.optimizer, spec.batch, log=steps.log)  # fmt: skip

        steps.run("fit", f"alpha {alpha:g}, {epochs} epochs, {spec.optimizer}, batch {spec.batch}", fit_saved)
    return fitted


def export_step(recipe: Recipe, run: Path, fitted: Path) -> Path:
    """RUN/td-recipe.pt: the fitted network with the recipe's play defaults."""
    dest = run / PRODUCT
    if not dest.exists():
        export_network(fitted, dest, make_game(recipe.game), recipe.play_defaults)
    return dest


# -- the final matches, the curve ---------------------------------------------------------------------------------


def final_step(recipe: Recipe, run: Path, steps: Steps, network: Path, play_matches: PlayMatches) -> dict[str, Any]:
    """The network at 0-ply against each opponent; {opponent: {games, win, ppg}} (RUN/final.json)."""
    out = run / "final.json"
    if out.exists():
        return json.loads(out.read_text())
    db, agent, opponents = run / "final.sqlite", f"td:{network},ply=0", list(recipe.opponents)
    game = recipe.game.split(",")[0]  # the network keeps its own inputs' options
    steps.run("final", f"{agent} against {', '.join(opponents)}, {recipe.final_games} games each",
              lambda: play_matches(game, agent, opponents, recipe.final_games, db, recipe.final_workers,
                                   db.exists()))  # fmt: skip
    results = match_results(db, opponents)
    atomic_write(out, json.dumps(results, indent=1) + "\n")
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


def plot(recipe: Recipe, run: str | Path, dest: str | Path) -> Path | None:
    """Win share and ppg against each in-run opponent by games played; the final matches as stars at the end.
    None (nothing drawn) before the first evaluated checkpoint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run, dest = Path(run), Path(dest)
    metrics = run / "metrics.jsonl"
    rows = [json.loads(line) for line in metrics.read_text().splitlines() if line.strip()] if metrics.exists() else []
    rows = [r for r in rows if "score" in r]
    if not rows:
        return None
    finals = json.loads((run / "final.json").read_text()) if (run / "final.json").exists() else {}
    steps = json.loads((run / STEPS).read_text()) if (run / STEPS).exists() else {}
    extra_cpu = sum(v.get("cpu_s", 0.0) for k, v in steps.items() if k in ("targets", "fit"))
    fig, (ax_win, ax_ppg) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    x = [r["games"] for r in rows]
    for opp in recipe.opponents:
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
    budget = f" of {recipe.budget_core_hours:g}" if recipe.budget_core_hours else ""
    stars = ", star: distilled" if finals else ""
    ax_win.set_title(f"{run.name}: {recipe.game}, {core_h:.1f}{budget} core-hours{stars}")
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
