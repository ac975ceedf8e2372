"""Lookahead targets: fit a td network's 0-ply outputs to its own 1-ply values (its search distilled into it).

One round: play greedy self-play games with the network and keep the afterstates it learns from (not
finished, no exact value) — with `candidates` > 1 also each turn's next best plays at 0-ply (up to that many
within `within` of the best), the alternatives a move choice weighs and TD(λ) never learns from; value each by
1-ply lookahead — over the opponent's rolls, the outputs of the opponent's best 0-ply reply (exact at finished
games and, with `exact`, where the game knows the value), probability-weighted, every output its own target;
then fit the network to them by minibatches on the squared error (the TD update's loss, with the expected next
value in place of the sampled one), by SGD or Adam. With `centred`, each turn's targets are first moved to the
network's own mean over that turn (`centred_targets`): the fit learns the differences between a turn's plays,
which decide its move, and leaves the level of the position alone. The 1-ply value has no dice noise in it and
sees one roll further, so the fit moves the 0-ply network towards its 1-ply player; later rounds value fresh
positions with the fitted network (fitted value iteration).

The targets can also be made once and kept (`make_targets`, `save_targets`: .npz of the encoded positions, their
targets and turns), joined from several processes' files (`load_targets`) and fitted at several step sizes
(`fit_targets`), each fit written in the shipped form (`write_network`). Entry points: `selfplay train td-distill`
(selfplay/trainers/td.py; experiments with one network) and the distillation step of the recipe that made
`td:builtin` (training/td/recipe.py: one process per seed makes targets, then one fit).
"""

from __future__ import annotations

import random
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from games import Game, State
from games.base import sample_outcome
from games.spec import make_game
from training import checkpoints
from training.td.checkpoint import KIND, load_checkpoint, save_checkpoint
from training.td.config import TDConfig
from training.td.heads import Head
from training.td.lookahead import (
    afterstates,
    batch_values,
    best_index,
    encode,
    evaluate_afterstates,
    evaluate_states,
    game_over_payoff,
    node_argmax,
    outputs,
    past_cube,
    single_decider_roll,
)  # fmt: skip
from training.td.network import TDNetwork


def sample_turns(
    game: Game,
    net: TDNetwork,
    head: Head,
    n: int,
    rng: random.Random,
    exact: bool,
    candidates: int = 1,
    within: float = 0.0,
) -> list[list[tuple[State, int]]]:
    """(afterstate, mover) pairs from greedy 0-ply self-play games, `n` in all, grouped by the turn that made them.

    A turn gives the afterstate it chose — the positions TD(λ) learns from — and, with `candidates` > 1, its
    next best afterstates at 0-ply, up to `candidates` in all within `within` equity of the best (the chosen one
    first); finished or exactly known afterstates are left out. The game goes on with the best.
    """
    turns: list[list[tuple[State, int]]] = []
    total = 0
    while total < n:
        state = game.initial_state()
        while not state.is_terminal() and total < n:
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
                continue
            mover = state.current_player
            ts = afterstates(state)
            eq, _ = evaluate_afterstates(net, head, ts, mover)
            chosen = best_index(eq, rng)
            order = [chosen]
            if candidates > 1:  # the rest only when asked for: no sort on the plain path
                order += [i for i in np.argsort(-eq, kind="stable").tolist() if i != chosen][: candidates - 1]
            turn = []
            for i in order:
                after = ts[i].afterstate
                known = after.is_terminal() or (exact and game.exact_value(after, mover) is not None)
                if eq[i] >= eq[chosen] - within and not known:
                    turn.append((after, mover))
            turn = turn[: n - total]
            if turn:
                turns.append(turn)
                total += len(turn)
            state = ts[chosen].afterstate
            if state.is_terminal() or (exact and game.exact_value(state, mover) is not None):
                break  # the rest of the game is known: TD stops here too
    return turns


def sample_positions(
    game: Game,
    net: TDNetwork,
    head: Head,
    n: int,
    rng: random.Random,
    exact: bool,
    candidates: int = 1,
    within: float = 0.0,
) -> list[tuple[State, int]]:
    """`sample_turns`' `n` (afterstate, mover) pairs, one list."""
    return [p for turn in sample_turns(game, net, head, n, rng, exact, candidates, within) for p in turn]


def turn_ids(turns: Sequence[Sequence[tuple[State, int]]]) -> np.ndarray:
    """The turn index [N] of each position of `sample_turns`' turns, flattened in order."""
    return np.repeat(np.arange(len(turns)), [len(t) for t in turns])


def centred_targets(current: np.ndarray, targets: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """Targets [N, n] moved so that each turn's mean is the network's `current` mean [N, n] over that turn.

    Only the differences between a turn's afterstates decide its move; fitted to these, the network learns
    its targets' differences within each turn (`turn` [N]: the turn index of each row) and keeps its level.
    """
    counts = np.bincount(turn)[:, None]  # [T, 1]
    shift = np.zeros((len(counts), targets.shape[1]))
    np.add.at(shift, turn, current - targets)
    return (targets + (shift / np.maximum(counts, 1))[turn]).astype(np.float32)


def _reply_outputs(head: Head, reply: State, opponent: int, row: np.ndarray, exact: bool) -> np.ndarray:
    """The outputs [n] of the opponent's chosen afterstate, its view: exact where the game is over or known."""
    payoff = game_over_payoff(reply, opponent)
    if payoff is not None:
        return head.target(payoff)
    if exact:
        value = reply.game.exact_value(reply, opponent)
        if value is not None:
            return head.gammonless_target(value)
    return row


def lookahead_targets(
    net: TDNetwork, head: Head, positions: Sequence[tuple[State, int]], exact: bool, batch: int = 16
) -> np.ndarray:
    """The 1-ply values of afterstates, every output from its mover's view: [N, n] float32.

    Each `batch` of positions goes to the game's `roll_batch` per mover (every roll's replies in one pass, no
    decision node made); where the game refuses (an outcome that is no decision), node by node.
    """
    out = np.zeros((len(positions), head.n), dtype=np.float32)
    saved, net.exact = net.exact, exact
    try:
        for lo in range(0, len(positions), batch):
            ks = range(lo, min(lo + batch, len(positions)))
            by_mover: dict[int, list[int]] = {}
            for k in ks:
                by_mover.setdefault(positions[k][1], []).append(k)
            for mover, group in by_mover.items():
                if not _rolled_targets(net, head, positions, group, mover, exact, out):
                    node_targets(net, head, positions, group, exact, out)
    finally:
        net.exact = saved
    return out


def _rolled_targets(
    net: TDNetwork, head: Head, positions: Sequence[tuple[State, int]], group: list[int], mover: int, exact: bool,
    out: np.ndarray,
) -> bool:  # fmt: skip
    """Add the group's targets to `out` from one roll batch of its afterstates; False (nothing added) where it
    has none (`single_decider_roll`)."""
    single = single_decider_roll([past_cube(positions[k][0]) for k in group])
    if single is None:
        return False
    rolled, replier = single
    eq, rows = batch_values(net, head, rolled.afterstates, replier)  # [M], [M, n]
    best = node_argmax(eq, rolled.afterstates.node).tolist()  # [D]
    for owner, p, j in zip(rolled.owner.tolist(), rolled.prob.tolist(), best, strict=True):
        reply = _reply_outputs(head, rolled.afterstates.state(j), replier, rows[j], exact)
        out[group[owner]] += p * head.from_p0(head.to_p0(reply, replier), mover)
    return True


def node_targets(
    net: TDNetwork, head: Head, positions: Sequence[tuple[State, int]], group: list[int], exact: bool,
    out: np.ndarray,
) -> None:  # fmt: skip
    """Add the group's targets to `out` node by node: each outcome made, one forward pass per replier."""
    groups: dict[int, tuple[list[tuple[int, float, int, int]], list[State]]] = {}  # replier -> spans, states
    for k in group:
        after, mover = positions[k]
        after = past_cube(after)
        for outcome, p in after.chance_outcomes():
            node = after.apply(outcome)
            payoff = game_over_payoff(node, mover)
            if payoff is not None:
                out[k] += p * head.target(payoff)
                continue
            spans, states = groups.setdefault(node.current_player, ([], []))
            ts = afterstates(node)
            spans.append((k, p, len(states), len(states) + len(ts)))
            states.extend(t.afterstate for t in ts)
    for replier, (spans, states) in groups.items():
        eq, acts = evaluate_states(net, head, states, replier)  # one forward pass for every roll's replies
        rows = outputs(acts)  # [M, n]
        for k, p, a, b in spans:
            j = a + int(np.argmax(eq[a:b]))
            reply = _reply_outputs(head, states[j], replier, rows[j], exact)
            out[k] += p * head.from_p0(head.to_p0(reply, replier), positions[k][1])


def encode_positions(net: TDNetwork, positions: Sequence[tuple[State, int]]) -> np.ndarray:
    """The network inputs [N, D] float32 of (afterstate, mover) pairs, each from its mover's view."""
    x = np.zeros((len(positions), net.sizes[0]), dtype=np.float32)
    for mover in {m for _, m in positions}:
        rows = [i for i, (_, m) in enumerate(positions) if m == mover]
        x[rows] = encode([positions[i][0] for i in rows], mover, net.encoder)[:, : net.sizes[0]]
    return x


OPTIMIZERS = {"sgd": torch.optim.SGD, "adam": torch.optim.Adam}


def fit(
    net: TDNetwork,
    x: np.ndarray,
    targets: np.ndarray,
    alpha: float,
    epochs: int,
    rng: random.Random,
    batch: int = 32,
    optimizer: str = "sgd",
) -> float:
    """Minibatches of inputs x [N, D] (`encode_positions`) on ½ Σ (output − target)² summed over a batch; returns
    the last epoch's mean loss. `optimizer` "sgd": α per position, as a TD step; "adam": Adam's step size α."""
    if optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer {optimizer!r}: give one of {', '.join(OPTIMIZERS)}")
    X, T = torch.from_numpy(x), torch.from_numpy(np.ascontiguousarray(targets, dtype=np.float32))
    opt = OPTIMIZERS[optimizer](net.parameters(), lr=alpha)
    order = list(range(len(x)))
    loss_sum = 0.0
    for _ in range(epochs):
        rng.shuffle(order)
        loss_sum = 0.0
        for lo in range(0, len(order), batch):
            idx = torch.tensor(order[lo : lo + batch])
            loss = 0.5 * ((net(X[idx]) - T[idx]) ** 2).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_sum += loss.detach().item()
    return loss_sum / max(1, len(order))


def mean_loss(net: TDNetwork, x: np.ndarray, targets: np.ndarray) -> float:
    """The mean of ½ Σ (output − target)² per position, as `fit` reports it."""
    with torch.no_grad():
        out = net(torch.from_numpy(x)).numpy()
    return float(0.5 * ((out - targets) ** 2).sum() / max(1, len(x)))


def choice_agreement(net: TDNetwork, head: Head, x: np.ndarray, targets: np.ndarray, turn: np.ndarray) -> float:
    """The share of turns with two or more rows where the network's best row (by equity) is the targets' best.

    A within-turn gauge of a fit: the move a turn's targets choose, which the loss (spent mostly on each
    turn's level) does not show. NaN when no turn has two rows.
    """
    with torch.no_grad():
        ours = head.equity(net(torch.from_numpy(x)).numpy())  # [N]
    theirs = head.equity(targets)  # [N]
    starts = np.flatnonzero(np.r_[True, turn[1:] != turn[:-1]])
    sizes = np.diff(np.r_[starts, len(turn)])
    agree = [
        int(np.argmax(ours[a : a + k])) == int(np.argmax(theirs[a : a + k]))
        for a, k in zip(starts.tolist(), sizes.tolist(), strict=True)
        if k > 1
    ]
    return float(np.mean(agree)) if agree else float("nan")


def distill(
    game: Game,
    net: TDNetwork,
    head: Head,
    positions: int,
    rounds: int,
    epochs: int,
    alpha: float,
    seed: int,
    exact: bool,
    report: Callable[[dict], None] | None = None,
    candidates: int = 1,
    within: float = 0.0,
    centred: bool = False,
    optimizer: str = "sgd",
    batch: int = 32,
) -> TDNetwork:
    """`rounds` rounds of fresh positions, their 1-ply targets (`centred`: `centred_targets`) and a fit; the
    network is changed in place."""
    if net.race is not None:
        raise ValueError("distill fits one network; this one has a race network")
    rng = random.Random(seed)
    for r in range(rounds):
        turns = sample_turns(game, net, head, positions, rng, exact, candidates, within)
        found = [q for t in turns for q in t]
        targets = lookahead_targets(net, head, found, exact)
        x = encode_positions(net, found)
        if centred:
            targets = centred_targets(outputs(net.forward_np(x)), targets, turn_ids(turns))
        last = fit(net, x, targets, alpha, epochs, rng, batch, optimizer)
        if report:
            report({"round": r + 1, "positions": len(found), "loss": last})
    return net


# -- saved targets, fits of them, and the distilled network in the shipped form ---------------------------------
# (`selfplay train td-distill` and the recipe's distillation, training/td/recipe.py, run these.)


@dataclass
class Targets:
    """Encoded positions x [N, D], their 1-ply targets [N, n] and the turn index [N] of each (turns in order)."""

    x: np.ndarray
    targets: np.ndarray
    turn: np.ndarray


def network_game(path: str | Path, spec: str | None = None) -> Game:
    """The game a td network plays: `spec`, or the network's own game and options (e.g. backgammon,features=hand)."""
    if spec is None:
        payload = checkpoints.load(path, kind=KIND)
        options = payload.get("game_options") or {}
        spec = ",".join([payload["game"], *(f"{k}={v}" for k, v in options.items())])
    return make_game(spec)


def make_targets(
    game: Game, net: TDNetwork, head: Head, positions: int, seed: int, exact: bool = True, candidates: int = 1,
    within: float = 0.0,
) -> Targets:  # fmt: skip
    """`positions` afterstates of the network's greedy self-play (`sample_turns`, seeded), encoded, with their
    1-ply targets (`lookahead_targets`)."""
    turns = sample_turns(game, net, head, positions, random.Random(seed), exact, candidates, within)
    found = [q for t in turns for q in t]
    turn = turn_ids(turns)
    targets = lookahead_targets(net, head, found, exact)
    return Targets(encode_positions(net, found), targets, turn)


def save_targets(path: str | Path, t: Targets) -> Path:
    """Write the targets as .npz (x, targets, turn), atomically; returns the path."""
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, x=t.x, targets=t.targets, turn=t.turn)
    tmp.replace(path)
    return path


def load_targets(paths: Sequence[str | Path], inputs: int, n: int) -> Targets:
    """Saved targets (`save_targets`), several files joined (each file's turns after the last's); ValueError
    (one line) for a file that is not one, or for inputs / outputs that are not the network's `inputs` / `n`."""
    saved = []
    for f in paths:
        try:
            with np.load(f) as d:
                saved.append({k: d[k] for k in ("x", "targets", "turn")})
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
            raise ValueError(f"{f}: not a file of saved targets (td-distill --save-targets) ({e})") from None
    x = np.concatenate([d["x"] for d in saved])
    targets = np.concatenate([d["targets"] for d in saved])
    offsets = np.cumsum([0] + [int(d["turn"].max()) + 1 for d in saved[:-1]])
    turn = np.concatenate([d["turn"] + o for d, o in zip(saved, offsets, strict=True)])
    if x.shape[1] != inputs or targets.shape[1] != n:
        raise ValueError(
            f"saved targets: inputs {x.shape[1]} / outputs {targets.shape[1]}, the network has {inputs} / {n}"
        )
    return Targets(x, targets, turn)


def parse_fits(text: str) -> list[tuple[float, int]] | None:
    """[(alpha, epochs)] from "A:E,A:E,..." (alpha > 0, epochs >= 1); None if it does not read so."""
    fits = []
    for pair in text.split(","):
        try:
            a, e = pair.split(":")
            alpha, epochs = float(a), int(e)
        except ValueError:
            return None
        if not (alpha > 0 and epochs >= 1):
            return None
        fits.append((alpha, epochs))
    return fits


def fit_path(out: str | Path, alpha: float, epochs: int) -> Path:
    """Where the fit at (alpha, epochs) of `fit_targets` goes: OUT with "-aA-eE" before its suffix."""
    out = Path(out)
    return out.with_name(f"{out.stem}-a{alpha:g}-e{epochs}{out.suffix}")


def fit_targets(
    init: str | Path, game: Game, t: Targets, fits: Sequence[tuple[float, int]], out: str | Path, fit_seed: int = 0,
    holdout: float = 0.05, centred: bool = False, optimizer: str = "sgd", batch: int = 32,
    log: Callable[[str], None] = print,
) -> list[Path]:  # fmt: skip
    """Fit a fresh copy of the network `init` to the targets for each (alpha, epochs), shuffled by `fit_seed`, the
    last `holdout` share of the positions (from a turn's start) kept out and scored; each fitted network is written
    to `fit_path(out, alpha, epochs)` in the shipped form (`write_network`). Returns those paths."""
    net, head, cfg, payload = load_checkpoint(init, game)
    x, targets, turn = t.x, t.targets, t.turn
    if centred:
        targets = centred_targets(outputs(net.forward_np(x)), targets, turn)
    cut = len(x) - int(holdout * len(x))
    cut = int(np.searchsorted(turn, turn[cut])) if cut < len(x) else cut  # at a turn's start
    held = (x[cut:], targets[cut:], turn[cut:])
    log(
        f"held-out loss of the network as it was: {mean_loss(net, *held[:2]):.4g},"
        f" its choice agrees with the targets' in {choice_agreement(net, head, *held):.1%} of the turns"
    )
    written = []
    for alpha, epochs in fits:
        net, head, cfg, payload = load_checkpoint(init, game)
        last = fit(net, x[:cut], targets[:cut], alpha, epochs, random.Random(fit_seed), batch, optimizer)
        dest = write_network(fit_path(out, alpha, epochs), net, game, cfg, payload)
        written.append(dest)
        log(
            f"alpha {alpha:g}, {epochs} epochs: loss {last:.4g}, held out {mean_loss(net, *held[:2]):.4g},"
            f" choice agreement {choice_agreement(net, head, *held):.1%} -> {dest}"
        )
    return written


def write_network(dest: str | Path, net: TDNetwork, game: Game, cfg: TDConfig, payload: dict) -> Path:
    """The fitted network in the shipped form, with the source's counts and play defaults (`payload`: the
    source's checkpoint)."""
    extra = payload.get("extra") or {}
    return save_checkpoint(
        dest, net.encoder or game, net, cfg, int(payload["step"]), int(extra.get("turns", 0)), slim=True,
        play_defaults=extra.get("play_defaults") or {},
    )  # fmt: skip
