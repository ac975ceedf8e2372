"""The AlphaZero loop, top to bottom: self-play -> train -> evaluate, one iteration at a time.

Run folder (RUN):
    config.toml          the run's AlphaZeroConfig
    metrics.jsonl        one line per finished iteration (self-play, losses, evaluation)
    buffer/iter-NNNN.npz each iteration's samples (the replay window is rebuilt from these)
    checkpoints/iter-NNNN.pt   the network after iteration N (iter-0000: the initial one)
    latest.pt            everything needed to resume (network, optimiser, best network, RNG)
    best.pt              the current best network (an `az:RUN/best.pt,sims=N` agent)
    arena.sqlite, elo.png  the evaluation games and the Elo plot, from `selfplay train alphazero`'s evaluator
Evaluation goes through the `evaluate` callback (training/evaluation.py): each evaluated
iteration asks for its candidate to be rated against eval.baselines and the current best.
An iteration counts as done when latest.pt is written (its last step), so a run killed at any
moment resumes (`resume=True`) from the last finished iteration and loses only the one in progress.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

import games
from games.base import derive_seed
from games.spec import GameSpec
from training import checkpoints
from training.alphazero import buffer as replay
from training.alphazero.config import AlphaZeroConfig, check_resumable, to_toml
from training.alphazero.evaluation import minimax_agreement
from training.alphazero.net import head_value, l2_penalty, level_targets, make_net, resolve_device, state_dict_numpy
from training.alphazero.selfplay import SelfPlayPool
from training.evaluation import EvalRequest, Evaluator, Opponent
from training.run import RunFolder
from training.threads import torch_threads

KIND = "alphazero"
ENCODING = 1  # observation encoding version: the games' own observation()


def learning_rate(cfg: AlphaZeroConfig, iteration: int) -> float:
    """The learning rate of `iteration` (1-based) under the schedule."""
    t = cfg.train
    if t.lr_schedule == "constant" or cfg.iterations <= 1:
        return t.lr
    frac = (iteration - 1) / (cfg.iterations - 1)
    return t.lr_min + (t.lr - t.lr_min) * 0.5 * (1.0 + math.cos(math.pi * frac))


def make_optimizer(cfg: AlphaZeroConfig, net: torch.nn.Module) -> torch.optim.Optimizer:
    """Adam or SGD with momentum (L2 is in the loss, not the optimiser)."""
    if cfg.train.optimizer == "sgd":
        return torch.optim.SGD(net.parameters(), lr=cfg.train.lr, momentum=0.9)
    return torch.optim.Adam(net.parameters(), lr=cfg.train.lr)


def save_net(
    path: Path, cfg: AlphaZeroConfig, model: dict[str, torch.Tensor], step: int, extra: dict | None = None
) -> None:
    """An alphazero checkpoint (atomic)."""
    checkpoints.save(
        path, kind=KIND, **checkpoints.game_fields(cfg.game), model=model, config=cfg.to_dict(), step=step,
        encoding=ENCODING, extra=extra,
    )  # fmt: skip


def train_run(
    cfg: AlphaZeroConfig,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
    evaluate: Evaluator | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the iterations of `cfg` in folder `out`; returns the metrics of the iterations run.

    `evaluate` rates the candidates (without it, only eval.minimax_check is measured).
    """
    cfg.check()
    run = RunFolder(out, width=4)
    run.check(resume)
    out = run.path
    game = GameSpec.parse(cfg.game).make()
    device = resolve_device(cfg.device)  # self-play resolves it the same way (SelfPlayPool)
    latest_path, best_path = run.latest, run.best
    buffer_dir = out / "buffer"
    if cfg.threads:
        torch_threads(cfg.threads)

    # --- set up or resume ---------------------------------------------------------------------
    net = make_net(game, cfg.net, seed=derive_seed(cfg.seed, "init")).to(device)
    optimizer = make_optimizer(cfg, net)
    if resume:
        ckpt = checkpoints.load(latest_path, kind=KIND, game=game.name)
        check_resumable(AlphaZeroConfig.from_dict(ckpt["config"]), cfg)
        net.load_state_dict(ckpt["model"])
        optimizer.load_state_dict(ckpt["extra"]["optimizer"])
        for state in optimizer.state.values():  # fresh memory: tensors read from a file may sit unaligned,
            for k, v in state.items():  # and vectorised kernels then round differently
                if torch.is_tensor(v):
                    state[k] = v.clone()
        best_model = ckpt["extra"]["best_model"]
        best_iteration = int(ckpt["extra"]["best_iteration"])
        torch.set_rng_state(ckpt["extra"]["torch_rng"])
        done = int(ckpt["step"])
    else:
        torch.manual_seed(derive_seed(cfg.seed, "torch"))
        best_model = {k: v.detach().clone() for k, v in net.state_dict().items()}
        best_iteration = 0
        done = 0
        save_net(run.checkpoint(0), cfg, best_model, 0)
        save_net(best_path, cfg, best_model, 0)
    out.mkdir(parents=True, exist_ok=True)
    run.write_config(to_toml(cfg))
    replay.truncate(buffer_dir, done)  # samples of an iteration that did not finish
    window = replay.load_window(buffer_dir, cfg.train.buffer_size, game.observation_shape, game.num_actions, done)
    run.truncate_metrics("iteration", done)
    writer = _tensorboard(out) if cfg.tensorboard else None
    rows: list[dict[str, Any]] = []
    if done == 0 and not run.metrics.exists():  # the initial network, so the Elo curve starts at 0
        row0: dict[str, Any] = {"iteration": 0, "best_iteration": 0}
        if cfg.eval.games and cfg.eval.baselines:
            row0["eval"] = evaluate_iteration(
                replace(cfg, eval=replace(cfg.eval, best_games=0)), game, net, run, 0, 0, evaluate
            )
        run.append_metrics(row0)
        rows.append(row0)
        tqdm.write(format_row(row0))
    pool = SelfPlayPool(cfg.selfplay.workers, cfg.backend, cfg.ray_address or None)
    try:
        for it in range(done + 1, cfg.iterations + 1):
            t_iter = time.perf_counter()
            row: dict[str, Any] = {"iteration": it}

            # --- self-play with the best network (the latest one when gating is off) -----------
            weights = {k: v.cpu().numpy() for k, v in best_model.items()} if cfg.eval.gating else state_dict_numpy(net)
            n_chunks = -(-cfg.selfplay.games // cfg.selfplay.parallel_games)
            seeds = [derive_seed(cfg.seed, it, "selfplay", i) for i in range(n_chunks)]
            t0 = time.perf_counter()
            with tqdm(
                total=cfg.selfplay.games, desc=f"iter {it} self-play", unit="game", disable=not progress, leave=False
            ) as bar:
                samples, stats = pool.play(game, cfg, weights, seeds, progress=bar.update)
            wall = time.perf_counter() - t0
            row["selfplay"] = {**stats.summary(), "wall_s": wall, "decisions_per_s": stats.decisions / max(wall, 1e-9)}
            window.add(it, samples)
            replay.save_iteration(buffer_dir, it, samples)
            row["buffer"] = len(window)

            # --- train on the replay window --------------------------------------------------
            lr = learning_rate(cfg, it)
            for group in optimizer.param_groups:
                group["lr"] = lr
            rng = np.random.default_rng(derive_seed(cfg.seed, it, "train"))
            steps = cfg.train.steps if len(window) >= max(cfg.train.min_buffer, 1) else 0
            sums = {"value": 0.0, "policy": 0.0, "l2": 0.0, "total": 0.0}
            net.train()
            t0 = time.perf_counter()
            for _ in tqdm(range(steps), desc=f"iter {it} train", unit="step", disable=not progress, leave=False):
                batch = window.sample(cfg.train.batch_size, rng)
                # torch.tensor copies into torch's 64-byte-aligned memory: numpy's alignment varies from run to
                # run, and vectorised kernels round differently with it, which would make resumed runs drift.
                obs = torch.tensor(batch.obs, device=device)  # [B, *shape]
                target_pi = torch.tensor(batch.policy, device=device)  # [B, A]
                target_v = torch.tensor(batch.value, device=device)  # [B]
                legal = torch.tensor(batch.legal, device=device)  # [B, A]
                logits, raw = net.heads(obs, legal)  # [B, A], [B, 1 or 2m]
                value = head_value(raw, net.levels, net.max_payoff)  # [B]
                loss_v = F.mse_loss(value, target_v)
                if net.levels:  # the outcome's levels too (gammons apart from wins), by cross-entropy
                    outcome = torch.tensor(batch.outcome, device=device)  # [B]
                    loss_v = loss_v + F.binary_cross_entropy_with_logits(raw, level_targets(outcome, net.levels))
                loss_p = -(target_pi * F.log_softmax(logits, dim=-1)).sum(-1).mean()
                loss_l2 = cfg.train.l2 * l2_penalty(net)
                loss = loss_v + loss_p + loss_l2
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                for k, v in (("value", loss_v), ("policy", loss_p), ("l2", loss_l2), ("total", loss)):
                    sums[k] += float(v.detach())
            net.eval()
            row["train"] = {"steps": steps, "lr": lr, "wall_s": time.perf_counter() - t0}
            row["train"].update({f"loss_{k}": v / max(steps, 1) for k, v in sums.items()})
            candidate_model = {k: v.detach().cpu().clone() for k, v in net.state_dict().items()}
            save_net(run.checkpoint(it), cfg, candidate_model, it)

            # --- evaluate in the arena: vs the best (gating) and vs the baselines ----------------
            if it % cfg.eval.every == 0 or it == cfg.iterations:
                t0 = time.perf_counter()
                row["eval"] = evaluate_iteration(cfg, game, net, run, it, best_iteration, evaluate)
                row["eval"]["wall_s"] = time.perf_counter() - t0
                if cfg.threads:
                    torch_threads(cfg.threads)  # az agents played in this process set one thread
                vs_best = row["eval"].get("vs_best")
                promote = not cfg.eval.gating or (vs_best is not None and vs_best["score"] >= cfg.eval.gate_threshold)
            else:
                promote = not cfg.eval.gating
            if promote:
                best_model, best_iteration = candidate_model, it
                save_net(best_path, cfg, best_model, it)
            row["best_iteration"] = best_iteration
            row["wall_s"] = time.perf_counter() - t_iter

            # --- commit the iteration: metrics, then latest.pt (the resume point) ---------------
            run.append_metrics(row)
            extra = {
                "optimizer": optimizer.state_dict(),
                "best_model": best_model,
                "best_iteration": best_iteration,
                "torch_rng": torch.get_rng_state(),
            }
            save_net(latest_path, cfg, candidate_model, it, extra)
            replay.prune(buffer_dir, window.iterations)
            if writer is not None:
                _log_tensorboard(writer, row, it)
            rows.append(row)
            tqdm.write(format_row(row))
    finally:
        pool.close()
        if writer is not None:
            writer.close()
    return rows


def eval_request(cfg: AlphaZeroConfig, run: RunFolder, it: int, best_iteration: int) -> EvalRequest:
    """The request to rate iteration `it`'s candidate against eval.baselines and (best_games > 0) the best."""
    e = cfg.eval
    opponents = [Opponent(spec, e.games, spec=spec) for spec in e.baselines]
    if e.best_games:
        opponents.append(Opponent("vs_best", e.best_games, checkpoint=run.checkpoint(best_iteration)))
    out = run.path.as_posix()
    return EvalRequest(
        it, run.checkpoint(it), tuple(opponents), (cfg.seed, it, "eval"), f"alphazero:{out}:iter-{it:04d}"
    )


def evaluate_iteration(
    cfg: AlphaZeroConfig,
    game: games.Game,
    net: torch.nn.Module,
    run: RunFolder,
    it: int,
    best_iteration: int,
    evaluate: Evaluator | None,
) -> dict[str, Any]:
    """The candidate of iteration `it` rated (results by opponent, Elo) and, if asked, its minimax agreement."""
    result: dict[str, Any] = {}
    report = evaluate(eval_request(cfg, run, it, best_iteration)) if evaluate is not None else None
    if report is not None:
        for name, summary in report.matches.items():
            result[name] = summary.as_dict()
    if cfg.eval.minimax_check:
        agreement = minimax_agreement(game, net, str(next(net.parameters()).device))
        result["argmax_optimal"] = agreement.fraction
        result["positions"] = agreement.positions
    if report is not None and it in report.elo:
        result["elo"], result["elo_ci95"] = report.elo[it]
    return result


def format_row(row: dict[str, Any]) -> str:
    """One line per iteration for the terminal."""
    if "selfplay" in row:
        sp, tr = row["selfplay"], row["train"]
        text = (
            f"iter {row['iteration']:>3}: {sp['games']} games, {sp['decisions_per_s']:.0f} dec/s, "
            f"buffer {row['buffer']}, loss v {tr['loss_value']:.3f} p {tr['loss_policy']:.3f}"
        )
    else:
        text = f"iter {row['iteration']:>3}: the initial network"
    ev = row.get("eval", {})
    for k, v in ev.items():
        if isinstance(v, dict):
            text += f" | {k.split(',')[0][:24]} +{v['w']} ={v['d']} -{v['l']}"
    if "argmax_optimal" in ev:
        text += f" | argmax optimal {100 * ev['argmax_optimal']:.1f}%"
    if "elo" in ev:
        text += f" | Elo {ev['elo']:.0f}±{ev['elo_ci95']:.0f}"
    return text + (f" | {row['wall_s']:.1f} s" if "wall_s" in row else "")


def _tensorboard(out: Path) -> Any:
    """A SummaryWriter when tensorboard is installed, else None."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        tqdm.write("tensorboard is not installed; logging to metrics.jsonl only")
        return None
    return SummaryWriter(str(out / "tensorboard"))


def _log_tensorboard(writer: Any, row: dict[str, Any], step: int, prefix: str = "") -> None:
    """Every number of a metrics row as a scalar at `step`."""
    for k, v in row.items():
        if isinstance(v, dict):
            _log_tensorboard(writer, v, step, prefix + k + "/")
        elif isinstance(v, int | float) and not isinstance(v, bool) and k != "iteration":
            writer.add_scalar(prefix + k, v, step)
