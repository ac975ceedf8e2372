"""The Stochastic MuZero loop, top to bottom: self-play -> train (K-step unroll) -> evaluate, one iteration at a time.

Run folder (RUN):
    config.toml          the run's MuZeroConfig
    metrics.jsonl        one row per finished iteration (iteration, games, cpu_s, wall_s, self-play, losses, eval)
    buffer/iter-NNNN.npz each iteration's games (the replay window is rebuilt from these, with their symmetric copies)
    checkpoints/iter-NNNN.pt   the model after iteration N (iter-0000: the initial one)
    latest.pt            everything needed to resume (model, optimiser, RNG state)
    best.pt              the latest model (a `muzero:RUN/best.pt,sims=N` agent)
Evaluation goes through the `evaluate` callback (training/evaluation.py). An iteration counts as done
when latest.pt is written (its last step), so a killed run resumes from the last finished iteration.

Losses of one sampled position, unrolled K steps through the model (k = 0..K; recurrent steps weighted 1/K):
policy cross-entropy vs the search policy (decisions of the game only), value MSE vs the n-step target z
(0 past the end), and per transition: afterstate value MSE vs z, reward MSE, switch binary cross-entropy,
chance cross-entropy of sigma vs the encoder's code of the next observation (the code's gradient stopped),
and the VQ commitment ||encoder probabilities - code||^2 (transitions of the game only).
"""

from __future__ import annotations

import time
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
from training.deeprl import fresh_optimizer_state, optimal_fraction
from training.evaluation import EvalRequest, Evaluator, Opponent
from training.muzero import buffer as replay
from training.muzero.buffer import Batch
from training.muzero.config import MuZeroConfig, TrainConfig, check_resumable, to_toml
from training.muzero.evaluation import prior_actions
from training.muzero.net import MuZeroNet, NumpyModel, make_net
from training.muzero.selfplay import Trajectory, play_games, summary, symmetric_trajectories
from training.run import RunFolder
from training.threads import torch_threads

KIND = "muzero"
ENCODING = 1  # observation encoding version: the games' own observation(), flattened
LOSSES = ("policy", "value", "afterstate_value", "reward", "switch", "chance", "commitment", "total")


def save_net(
    path: Path, cfg: MuZeroConfig, model: dict[str, torch.Tensor], step: int, extra: dict | None = None
) -> None:
    """A muzero checkpoint (atomic)."""
    checkpoints.save(
        path, kind=KIND, **checkpoints.game_fields(cfg.game), model=model, config=cfg.to_dict(), step=step,
        encoding=ENCODING, extra=extra,
    )  # fmt: skip


def scale_gradient(x: torch.Tensor, scale: float) -> torch.Tensor:
    """`x` forward; its gradient times `scale` backward (MuZero halves the gradient into each recurrent step)."""
    return x * scale + x.detach() * (1.0 - scale)


def unroll_losses(net: MuZeroNet, batch: Batch, cfg: TrainConfig) -> dict[str, torch.Tensor]:
    """Every loss of one batch, unrolled `cfg.unroll` steps (see the module docstring); 'total' is their weighted sum."""
    t = {k: torch.tensor(v) for k, v in vars(batch).items()}  # copies: torch's aligned memory
    k_steps = batch.actions.shape[1]
    state = net.initial(t["obs"])  # [B, L]
    logits, value = net.predict(state)  # [B, A], [B]
    pm = t["policy_mask"]  # [B, K+1]

    def policy_ce(logits: torch.Tensor, k: int) -> torch.Tensor:
        ce = -(t["policy"][:, k] * F.log_softmax(logits, dim=-1)).sum(-1)  # [B]
        return (ce * pm[:, k]).sum() / pm[:, k].sum().clamp_min(1.0)

    out = {name: torch.zeros(()) for name in LOSSES}
    out["policy"] = policy_ce(logits, 0)
    out["value"] = F.mse_loss(value, t["value"][:, 0])
    w = 1.0 / k_steps
    for k in range(k_steps):
        sm = t["step_mask"][:, k]  # [B]
        n_live = sm.sum().clamp_min(1.0)
        after = net.afterstate(state, t["actions"][:, k])  # [B, L]
        sigma_logits, q = net.afterstate_predict(after)  # [B, C], [B]
        code, probs, onehot = net.encode(t["next_obs"][:, k])  # [B, C] each
        state, reward, switch_logit = net.step(after, code)
        state = scale_gradient(state, 0.5)
        logits, value = net.predict(state)
        chance_ce = -(onehot.detach() * F.log_softmax(sigma_logits, dim=-1)).sum(-1)  # [B]
        commit = ((probs - onehot.detach()) ** 2).sum(-1)  # [B]
        switch_bce = F.binary_cross_entropy_with_logits(switch_logit, t["switch"][:, k], reduction="none")
        out["afterstate_value"] = out["afterstate_value"] + w * F.mse_loss(q, t["value"][:, k])
        out["reward"] = out["reward"] + w * F.mse_loss(reward, t["reward"][:, k])
        out["switch"] = out["switch"] + w * (switch_bce * sm).sum() / n_live
        out["chance"] = out["chance"] + w * (chance_ce * sm).sum() / n_live
        out["commitment"] = out["commitment"] + w * (commit * sm).sum() / n_live
        out["value"] = out["value"] + w * F.mse_loss(value, t["value"][:, k + 1])
        out["policy"] = out["policy"] + w * policy_ce(logits, k + 1)
    out["total"] = (
        out["policy"]
        + cfg.value_weight * (out["value"] + out["afterstate_value"])
        + cfg.reward_weight * (out["reward"] + out["switch"])
        + out["chance"]
        + cfg.commitment * out["commitment"]
    )
    return out


def train_run(
    cfg: MuZeroConfig,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
    evaluate: Evaluator | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the iterations of `cfg` in folder `out`; returns the metrics of the iterations run."""
    cfg.check()
    run = RunFolder(out, width=4)
    run.check(resume)
    out = run.path
    game = GameSpec.parse(cfg.game).make()
    buffer_dir = out / "buffer"
    if cfg.threads:
        torch_threads(cfg.threads)

    # --- set up or resume ---------------------------------------------------------------------
    net = make_net(game, cfg.net, seed=derive_seed(cfg.seed, "init"))
    optimizer = torch.optim.AdamW(net.parameters(), lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
    if resume:
        ckpt = checkpoints.load(run.latest, kind=KIND, game=game.name)
        check_resumable(MuZeroConfig.from_dict(ckpt["config"]), cfg)
        checkpoints.load_weights(net, ckpt["model"], run.latest)
        optimizer.load_state_dict(ckpt["extra"]["optimizer"])
        fresh_optimizer_state(optimizer)
        torch.set_rng_state(ckpt["extra"]["torch_rng"])
        done = int(ckpt["step"])
        games_so_far = int(ckpt["extra"]["games"])
    else:
        torch.manual_seed(derive_seed(cfg.seed, "torch"))
        done, games_so_far = 0, 0
        model0 = {k: v.detach().clone() for k, v in net.state_dict().items()}
        save_net(run.checkpoint(0), cfg, model0, 0)
        save_net(run.best, cfg, model0, 0)
    out.mkdir(parents=True, exist_ok=True)
    run.write_config(to_toml(cfg))
    replay.truncate(buffer_dir, done)

    def expand(tr: Trajectory) -> list[Trajectory]:
        return symmetric_trajectories(game, tr) if cfg.selfplay.augment else [tr]

    window = replay.load_window(buffer_dir, cfg.train.buffer_size, cfg.train.td_steps, done, expand)
    run.truncate_metrics("iteration", done)
    rows: list[dict[str, Any]] = []
    if done == 0 and not run.metrics.exists():  # the initial network, so the curves start at 0
        row0: dict[str, Any] = {"iteration": 0, "games": 0, "wall_s": 0.0}
        row0["eval"] = evaluate_iteration(cfg, game, net, run, 0, evaluate)
        run.append_metrics(row0)
        rows.append(row0)
        tqdm.write(format_row(row0))
    bar = tqdm(total=cfg.iterations, initial=done, desc="muzero", unit="iter", disable=not progress)
    try:
        for it in range(done + 1, cfg.iterations + 1):
            t_iter = time.perf_counter()
            row: dict[str, Any] = {"iteration": it}

            # --- self-play with the latest model ---------------------------------------------
            net.eval()
            model = NumpyModel(net)
            seeds = [derive_seed(cfg.seed, it, "selfplay", i) for i in range(cfg.selfplay.games)]
            t0 = time.perf_counter()
            trajectories = play_games(game, model, cfg, seeds, progress, desc=f"iter {it} self-play")
            wall = time.perf_counter() - t0
            stats = summary(trajectories)
            row["selfplay"] = {**stats, "wall_s": wall, "decisions_per_s": stats["decisions"] / max(wall, 1e-9)}
            games_so_far += len(trajectories)
            row["games"] = games_so_far
            window.add(it, [x for tr in trajectories for x in expand(tr)])
            replay.save_iteration(buffer_dir, it, trajectories)
            row["buffer"] = len(window)

            # --- train on the replay window: K-step unrolls --------------------------------
            rng = np.random.default_rng(derive_seed(cfg.seed, it, "train"))
            sums = dict.fromkeys(LOSSES, 0.0)
            net.train()
            t0 = time.perf_counter()
            steps = cfg.train.steps
            for _ in tqdm(range(steps), desc=f"iter {it} train", unit="step", disable=not progress, leave=False):
                batch = window.sample(cfg.train.batch_size, cfg.train.unroll, game.num_actions, rng)
                losses = unroll_losses(net, batch, cfg.train)
                optimizer.zero_grad()
                losses["total"].backward()
                optimizer.step()
                for k, v in losses.items():
                    sums[k] += float(v.detach())
            net.eval()
            row["train"] = {"steps": steps, "wall_s": time.perf_counter() - t0}
            row["train"].update({f"loss_{k}": v / max(steps, 1) for k, v in sums.items()})
            candidate = {k: v.detach().clone() for k, v in net.state_dict().items()}
            save_net(run.checkpoint(it), cfg, candidate, it)
            save_net(run.best, cfg, candidate, it)

            # --- evaluate ----------------------------------------------------------------------
            if it % cfg.eval.every == 0 or it == cfg.iterations:
                t0 = time.perf_counter()
                row["eval"] = evaluate_iteration(cfg, game, net, run, it, evaluate)
                row["eval"]["wall_s"] = time.perf_counter() - t0
                if cfg.threads:
                    torch_threads(cfg.threads)  # agents played in this process set one thread
            row["wall_s"] = time.perf_counter() - t_iter

            # --- commit the iteration: metrics, then latest.pt (the resume point) ---------------
            run.append_metrics(row)
            extra = {"optimizer": optimizer.state_dict(), "torch_rng": torch.get_rng_state(), "games": games_so_far}
            save_net(run.latest, cfg, candidate, it, extra)
            replay.prune(buffer_dir, window.iterations)
            rows.append(row)
            bar.update(1)
            tqdm.write(format_row(row))
    finally:
        bar.close()
    return rows


def eval_request(cfg: MuZeroConfig, run: RunFolder, it: int) -> EvalRequest:
    """The request to rate iteration `it`'s checkpoint against eval.baselines."""
    opponents = tuple(Opponent(spec, cfg.eval.games, spec=spec) for spec in cfg.eval.baselines)
    return EvalRequest(
        it, run.checkpoint(it), opponents, (cfg.seed, it, "eval"), f"muzero:{run.path.as_posix()}:iter-{it:04d}"
    )


def evaluate_iteration(
    cfg: MuZeroConfig, game: games.Game, net: MuZeroNet, run: RunFolder, it: int, evaluate: Evaluator | None
) -> dict[str, Any]:
    """Iteration `it`'s results by opponent and Elo (from `evaluate`), and, if asked, the prior's minimax agreement."""
    result: dict[str, Any] = {}
    if evaluate is not None and cfg.eval.games and cfg.eval.baselines:
        report = evaluate(eval_request(cfg, run, it))
        for name, m in report.matches.items():
            result[name] = {**m.as_dict(), "losses_by_colour": list(m.losses_by_colour)}
        if it in report.elo:
            result["elo"], result["elo_ci95"] = report.elo[it]
    if cfg.eval.minimax_check:
        result["argmax_optimal"], result["positions"] = optimal_fraction(game, lambda s: prior_actions(net, s))
    return result


def format_row(row: dict[str, Any]) -> str:
    """One line per iteration for the terminal."""
    if "selfplay" in row:
        sp, tr = row["selfplay"], row["train"]
        text = (
            f"iter {row['iteration']:>3}: {sp['games']} games, {sp['decisions_per_s']:.0f} dec/s, buffer {row['buffer']},"
            f" loss p {tr['loss_policy']:.3f} v {tr['loss_value']:.3f} r {tr['loss_reward']:.3f}"
            f" chance {tr['loss_chance']:.3f}"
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
    return text + f" | cpu {row.get('cpu_s', 0):.0f} s"
