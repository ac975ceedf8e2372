"""What the deep-RL families (training/dqn/, training/pg/) share: the MLP, encoding, masking, evaluation rows.

- `MLP`: a small fully connected network over `state.observation(mover)` flattened. Action ids
  are in the mover's frame (docs/DESIGN.md), so one output head serves both colours.
- `encode(states)`: (observations [N, D] float32 from each mover's view, legal masks [N, A] bool).
- `masked_max` / `masked_argmax`: the max and argmax over legal actions only (illegal ones can
  never win, whatever the network says about them); an all-illegal row (a terminal state) is 0 / -1.
- `numpy_rng_state` / `set_numpy_rng_state`: a generator's state as JSON text (weights-only checkpoints).
- `eval_request`, `match_metrics`, `label`: the learners' evaluation requests and flat metrics rows.
- `optimal_fraction`: over every reachable position of a solvable game, how often a greedy
  chooser plays a minimax-optimal move (the tic-tac-toe target's 4,520 positions).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from games import Game, State
from games.base import derive_seed
from mcts.minimax import MinimaxAgent
from training import checkpoints
from training.alphazero.evaluation import reachable_positions
from training.config import to_toml
from training.evaluation import EvalReport, EvalRequest, Opponent

NEG = -1e9  # what an illegal action's value or logit is replaced by (finite: 0 * NEG stays 0)


class MLP(nn.Module):
    """Flat input [B, D] -> hidden layers (ReLU) -> [B, out]."""

    def __init__(self, inputs: int, hidden: Sequence[int], outputs: int):
        super().__init__()
        layers: list[nn.Module] = []
        width = inputs
        for h in hidden:
            layers += [nn.Linear(width, int(h)), nn.ReLU()]
            width = int(h)
        self.body = nn.Sequential(*layers)
        self.width = width  # the last hidden width (heads read from it)
        self.head = nn.Linear(width, outputs)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """[B, D] -> the last hidden layer [B, width]."""
        return self.body(x.flatten(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, D] (or [B, *observation_shape]) -> [B, out]."""
        return self.head(self.features(x))


def input_size(game: Game) -> int:
    """The flattened observation's length."""
    return int(np.prod(game.observation_shape))


def encode(states: Sequence[State]) -> tuple[np.ndarray, np.ndarray]:
    """(observations [N, D] float32 from each mover's view, legal masks [N, A] bool)."""
    game = states[0].game
    obs = np.stack([s.observation(s.current_player).reshape(-1) for s in states]).astype(np.float32)  # [N, D]
    mask = np.zeros((len(states), game.num_actions), dtype=bool)  # [N, A]
    for i, s in enumerate(states):
        mask[i, s.legal_actions()] = True
    return obs, mask


def masked(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """`values` [B, A] with illegal actions (mask False) set to NEG."""
    return values.masked_fill(~mask, NEG)


def masked_max(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The max over legal actions per row [B]; 0 for a row with none."""
    best = masked(values, mask).max(dim=-1).values
    return torch.where(mask.any(dim=-1), best, torch.zeros_like(best))


def masked_argmax(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The legal action of highest value per row [B] (lowest id on ties); -1 for a row with none."""
    best = masked(values, mask).argmax(dim=-1)
    return torch.where(mask.any(dim=-1), best, torch.full_like(best, -1))


def numpy_rng_state(rng: np.random.Generator) -> str:
    """A generator's state as JSON text (checkpoints are loaded weights-only)."""
    return json.dumps(rng.bit_generator.state)


def set_numpy_rng_state(rng: np.random.Generator, text: str) -> None:
    """Restore a generator from `numpy_rng_state` text."""
    rng.bit_generator.state = json.loads(text)


def fresh_optimizer_state(optimizer: torch.optim.Optimizer) -> None:
    """Copy a loaded optimiser's tensors into fresh memory (tensors read from a file may sit unaligned,
    and vectorised kernels then round differently, which would make a resumed run drift)."""
    for state in optimizer.state.values():
        for k, v in state.items():
            if torch.is_tensor(v):
                state[k] = v.clone()


def label(spec: str) -> str:
    """A metrics-key prefix for an agent spec: 'alphabeta:depth=2' -> 'alphabeta_depth_2'."""
    return "".join(c if c.isalnum() else "_" for c in spec).strip("_")


def eval_request(
    kind: str, seed: int, opponents: Sequence[str], games: int, out: Path, step: int, candidate: Path
) -> EvalRequest:
    """The request to rate the checkpoint written after `step` games against each opponent spec."""
    return EvalRequest(
        step,
        candidate,
        tuple(Opponent(spec, games, spec=spec) for spec in opponents),
        (seed, step, "eval"),
        f"{kind}:{out.as_posix()}:games-{step:08d}",
    )


def match_metrics(opponents: Sequence[str], report: EvalReport) -> dict[str, Any]:
    """Flat metrics of an evaluation: per opponent score, W/D/L, losses by colour; their mean score; Elo."""
    row: dict[str, Any] = {}
    for spec in opponents:
        m, key = report.matches[spec], label(spec)
        row[f"{key}_score"] = m.score
        row[f"{key}_wdl"] = [m.wins, m.draws, m.losses]
        row[f"{key}_losses_p0"], row[f"{key}_losses_p1"] = m.losses_by_colour
        if m.luck_ppg is not None:  # eval_luck: the luck-adjusted ppg (the same expectation, a smaller error)
            row[f"{key}_ppg"] = m.ppg
            row[f"{key}_ppg_se"] = float("nan") if m.ppg_se is None else m.ppg_se
            row[f"{key}_ppg_luck"], row[f"{key}_ppg_luck_se"] = m.luck_ppg
    row["score"] = float(np.mean([row[f"{label(s)}_score"] for s in opponents])) if opponents else 0.0
    return row


def optimal_fraction(game: Game, choose: Callable[[Sequence[State]], Sequence[int]]) -> tuple[float, int]:
    """(fraction of positions where `choose` plays a minimax-optimal move, positions) over every reachable one."""

    oracle = MinimaxAgent(seed=0)
    states = reachable_positions(game)
    chosen = choose(states)
    good = sum(int(a) in oracle.best_actions(s) for s, a in zip(states, chosen, strict=True))
    return good / len(states), len(states)


def greedy_actions(net: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], states: Sequence[State]) -> list[int]:
    """The masked argmax of `net(obs, mask)` (Q values or logits) for each state, in one batch."""
    obs, mask = encode(states)
    with torch.inference_mode():
        t_mask = torch.from_numpy(mask)
        out = net(torch.from_numpy(obs), t_mask)
    return masked_argmax(out, t_mask).tolist()


def through_chance(state: State, rng: np.random.Generator) -> State:
    """`state`, or the decision (or terminal) node after sampling its chance outcomes by their probabilities."""
    while state.is_chance():
        outcomes = state.chance_outcomes()
        p = np.array([q for _, q in outcomes], dtype=np.float64)
        state = state.apply(outcomes[int(rng.choice(len(outcomes), p=p / p.sum()))][0])
    return state


def opening(game: Game, random_start: int, rng: np.random.Generator) -> State:
    """A game's first decision node, or (random_start > 0) a live one 0..random_start random decisions in."""
    state = through_chance(game.initial_state(), rng)
    k = int(rng.integers(0, random_start + 1)) if random_start > 0 else 0
    for _ in range(k):
        nxt = through_chance(state.apply(int(rng.choice(state.legal_actions()))), rng)
        if nxt.is_terminal():
            break
        state = nxt
    return state


def run_loop(
    cfg: Any,
    game: Game,
    learner: Any,
    run: Any,
    resume: bool,
    kind: str,
    check_resumable: Callable[[Any, Any], None],
    net: Callable[[], nn.Module],
    play: Callable[[int], None],
    batch: int,
    save_net: Callable[..., Any],
    evaluate_checkpoint: Callable[..., dict[str, Any]],
    evaluate: Any,
    progress: Any,
) -> dict[str, Any]:
    """The deep-RL learners' loop (DQN, REINFORCE, PPO): resume or seed, play in batches, rate every eval_every.

    `learner` has `games`, `restore(ckpt) -> best score` and `state(best score)`; `net()` is the network
    checkpointed and `play(k)` plays and learns from k games. Returns the last metrics row.
    """
    import time

    best_score = -1.0
    if resume:
        ckpt = checkpoints.load(run.latest, kind=kind, game=cfg.game)
        check_resumable(ckpt["config"], cfg)
        best_score = learner.restore(ckpt)
    else:
        torch.manual_seed(derive_seed(cfg.seed, "torch"))
    run.write_config(to_toml(cfg.to_dict()))
    run.truncate_metrics("games", learner.games)
    t_start = time.perf_counter()
    last: dict[str, Any] = {"games": learner.games}

    def checkpoint_and_evaluate() -> dict[str, Any]:
        nonlocal best_score
        row = evaluate_checkpoint(cfg, game, learner, run, evaluate)
        row["wall_s"] = round(time.perf_counter() - t_start, 1)
        run.append_metrics(row)
        key = row.get("score", 0.0) + row.get("argmax_optimal", 0.0)
        if evaluate is None or key >= best_score:
            best_score = key
            save_net(run.best, cfg, net(), learner.games)
        save_net(run.latest, cfg, net(), learner.games, learner.state(best_score))  # the resume point
        if progress:
            progress(0, row)
        return row

    if learner.games == 0:
        last = checkpoint_and_evaluate()
    while learner.games < cfg.games:
        stop = min(cfg.games, (learner.games // cfg.eval_every + 1) * cfg.eval_every)
        while learner.games < stop:
            k = min(batch, stop - learner.games)
            play(k)
            if progress:
                progress(k, None)
        last = checkpoint_and_evaluate()
    return last
