"""The TD(λ) training loop: self-play until cfg.games, a checkpoint and an evaluation every cfg.eval_every.

Run folder (RUN, `training.run.RunFolder`):
    config.toml                    the run's TDConfig
    metrics.jsonl                  one row per evaluation (`{label}_win/_draw/_loss/_score/_ppg/_losses_p0/_p1`)
    checkpoints/iter-NNNNNNNN.pt   the network evaluated at that row
    latest.pt                      everything to resume exactly (traces, generator state)
    best.pt                        the best-scoring evaluated network
Evaluation goes through the `evaluate` callback (training/evaluation.py): the loop asks for
each checkpoint to be rated against cfg.eval_opponents and writes what comes back.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from games import Game
from training.config import to_toml
from training.evaluation import EvalReport, EvalRequest, Evaluator, Opponent
from training.run import RunFolder
from training.td.checkpoint import fork_network, restore_run, save_checkpoint
from training.td.config import TDConfig
from training.td.game import self_play_game, start_states
from training.td.learner import TDLambda
from training.td.network import TDNetwork, build_network
from training.td.workers import parallel_round, worker_pool, worker_setup

Progress = Callable[[int, dict[str, Any] | None], None]


def label(spec: str) -> str:
    """A metrics-key prefix for an agent spec: 'alphabeta:depth=2' -> 'alphabeta_depth_2'."""
    return "".join(c if c.isalnum() else "_" for c in spec).strip("_")


def eval_request(cfg: TDConfig, out: Path, games_done: int, candidate: Path) -> EvalRequest:
    """The request to rate the checkpoint written after `games_done` games against cfg.eval_opponents."""
    opponents = tuple(Opponent(spec, cfg.eval_games, spec=spec) for spec in cfg.eval_opponents)
    return EvalRequest(
        games_done, candidate, opponents, (cfg.seed, games_done, "eval"), f"td:{out.as_posix()}:games-{games_done:08d}"
    )


def match_metrics(cfg: TDConfig, report: EvalReport) -> dict[str, float]:
    """The flat metrics of an evaluation: per opponent W/D/L fractions, score, ppg, losses by colour; their mean score."""
    row: dict[str, float] = {}
    for spec in cfg.eval_opponents:
        m, key = report.matches[spec], label(spec)
        n = max(m.games, 1)
        row[f"{key}_win"] = m.wins / n
        row[f"{key}_draw"] = m.draws / n
        row[f"{key}_loss"] = m.losses / n
        row[f"{key}_score"] = m.score
        row[f"{key}_ppg"] = m.points / n
        row[f"{key}_losses_p0"] = m.losses_by_colour[0]
        row[f"{key}_losses_p1"] = m.losses_by_colour[1]
        if m.luck_ppg is not None:  # eval_luck: the luck-adjusted ppg (the same expectation, a smaller error)
            row[f"{key}_ppg_se"] = float("nan") if m.ppg_se is None else m.ppg_se
            row[f"{key}_ppg_luck"], row[f"{key}_ppg_luck_se"] = m.luck_ppg
    row["score"] = float(np.mean([row[f"{label(s)}_score"] for s in cfg.eval_opponents]))
    return row


def train(
    game: Game,
    cfg: TDConfig,
    out: str | Path,
    resume: bool = False,
    evaluate: Evaluator | None = None,
    progress: Progress | None = None,
    evaluate_runs: bool = True,
    init: str | Path | None = None,
) -> dict[str, Any]:
    """Self-play until cfg.games games, checkpointing (and evaluating, given `evaluate`) every cfg.eval_every.

    Returns the last metrics row. `evaluate_runs=False` writes latest.pt only (no checkpoints, no rows).
    Without `evaluate`, rows carry no match results and best.pt follows the latest checkpoint.
    `init` (a new run only): start from that checkpoint's network and game counts (a fork: fresh traces,
    dice from cfg.seed; wider cfg.hidden widens it, same function), evaluated first as the run's opening row.
    """
    cfg.check()
    if cfg.start_positions:
        start_states(game, cfg.start_positions)  # a bad list is an error before the run folder is touched
    if init is not None and resume:
        raise ValueError("init starts a new run from a network; resume continues this one: give one")
    forked = fork_network(init, game, cfg) if init is not None else None  # checked before the folder is opened
    run = RunFolder(out, width=8).open(resume)
    if resume:
        net, head, td, rng, games_done, turns_done = restore_run(run.latest, game, cfg)
    elif forked is not None:
        net, head, games_done, turns_done = forked
        td, rng = TDLambda(net, head, cfg.lam, cfg.gamma), random.Random(cfg.seed)
    else:
        net, head = build_network(game, cfg)
        td, rng, games_done, turns_done = TDLambda(net, head, cfg.lam, cfg.gamma), random.Random(cfg.seed), 0, 0
    run.write_config(to_toml(asdict(cfg)))
    run.truncate_metrics("games", games_done)
    last: dict[str, Any] = {"games": games_done, "turns": turns_done}
    t_start, turns_start, train_seconds = time.perf_counter(), turns_done, 0.0
    best_score = max((row.get("score", -1.0) for row in run.read_metrics()), default=-1.0)

    def checkpoint_and_evaluate(rate: float) -> dict[str, Any]:
        nonlocal best_score
        row = _checkpoint_and_evaluate(game, net, cfg, run, games_done, turns_done, rng, td, rate, evaluate,
                                       best_score)  # fmt: skip
        best_score = max(best_score, row.get("score", -1.0))
        if progress:
            progress(0, row)
        return row

    if (games_done == 0 or init is not None) and evaluate_runs:
        last = checkpoint_and_evaluate(0.0)
    pool = worker_pool(game, cfg) if cfg.workers > 1 else None  # one worker: this process, whatever the backend
    setup = worker_setup(game, cfg)
    try:
        while games_done < cfg.games:
            t0 = time.perf_counter()
            stop = min(cfg.games, (games_done // cfg.eval_every + 1) * cfg.eval_every)
            while games_done < stop:
                if pool is None:
                    turns_done += self_play_game(game, net, head, td, cfg, rng, cfg.alpha_at(games_done))
                    games_done += 1
                    if progress:
                        progress(1, None)
                else:
                    played, turns = parallel_round(pool, net, cfg, games_done, stop, setup)
                    games_done, turns_done = games_done + played, turns_done + turns
                    if progress:
                        progress(played, None)
            train_seconds += time.perf_counter() - t0
            rate = (turns_done - turns_start) / train_seconds if train_seconds else 0.0
            if evaluate_runs and (games_done % cfg.eval_every == 0 or games_done == cfg.games):
                last = checkpoint_and_evaluate(rate)
            else:
                save_checkpoint(run.latest, game, net, cfg, games_done, turns_done, rng, td)
                last = {"games": games_done, "turns": turns_done, "turns_per_s": rate}
    finally:
        if pool is not None:
            pool.close()
    last["wall_s"] = time.perf_counter() - t_start
    return last


def _checkpoint_and_evaluate(
    game: Game, net: TDNetwork, cfg: TDConfig, run: RunFolder, games_done: int, turns_done: int, rng: random.Random,
    td: TDLambda, rate: float, evaluate: Evaluator | None, best_score: float,
) -> dict[str, Any]:  # fmt: skip
    """Save iter-N and latest, have iter-N evaluated, append a metrics row, refresh best.pt."""
    it = save_checkpoint(run.checkpoint(games_done), game, net, cfg, games_done, turns_done)
    save_checkpoint(run.latest, game, net, cfg, games_done, turns_done, rng, td)
    row: dict[str, Any] = {"games": games_done, "turns": turns_done, "turns_per_s": round(rate, 1)}
    if evaluate is not None:
        t0 = time.perf_counter()
        row.update(match_metrics(cfg, evaluate(eval_request(cfg, run.path, games_done, it))))
        row["eval_s"] = round(time.perf_counter() - t0, 2)
    row["time"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    run.append_metrics(row)
    if evaluate is None or row["score"] > best_score:
        save_checkpoint(run.best, game, net, cfg, games_done, turns_done, slim=True)
    return row
