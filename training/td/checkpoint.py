"""TD checkpoints: the network, config and counts, plus traces and generator state to resume exactly.

`checkpoint_file(arg)` is where a td spec's argument becomes a file: `builtin` is the shipped network
(BUILTIN, backgammon only), anything else a path. Play defaults are td agent options (training/td/options.py).
"""

from __future__ import annotations

import hashlib
import json
import random
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from games import Game
from games.agent import AgentSpecError
from training import checkpoints
from training.td.config import TDConfig
from training.td.game import start_positions_sha256
from training.td.heads import Head
from training.td.learner import TDLambda
from training.td.network import TDNetwork, copy_as_race, ensemble, input_size, widened, with_inputs
from training.td.options import parse_play_defaults

KIND = "td"
ENCODING = 1  # bump when the network input changes meaning
BUILTIN = Path(__file__).resolve().parents[1] / "data" / "td-backgammon.pt"  # training/data/: the shipped network
BUILTIN_GAME = "backgammon"


def checkpoint_file(arg: str | Path, game: Game | None = None) -> Path:
    """The file a td spec's argument names: `builtin` is the shipped network (BUILTIN), anything else a path.

    With `game`: AgentSpecError (one line) where `builtin` is asked to play a game other than backgammon.
    """
    if str(arg) != "builtin":
        return Path(arg)
    if game is not None and game.name != BUILTIN_GAME:
        raise AgentSpecError(
            f"td:builtin is a {BUILTIN_GAME} network; train one for {game.name} (selfplay train td) and give td:PATH"
        )
    return BUILTIN


def _rng_state(rng: random.Random) -> str:
    return json.dumps(rng.getstate())


def _set_rng_state(rng: random.Random, text: str) -> None:
    version, internal, gauss = json.loads(text)
    rng.setstate((version, tuple(internal), gauss))


def save_checkpoint(
    path: str | Path, game: Game, net: TDNetwork, cfg: TDConfig, games_done: int, turns_done: int,
    rng: random.Random | None = None, td: TDLambda | None = None, slim: bool = False,
    play_defaults: dict[str, Any] | None = None,
) -> Path:  # fmt: skip
    """Write the run's state atomically (slim: the network only, for shipping; play_defaults: its agent options)."""
    extra: dict[str, Any] = {"turns": int(turns_done), "sizes": list(net.sizes)}
    if play_defaults:
        extra["play_defaults"] = dict(play_defaults)
    if not slim:
        extra["alpha"] = cfg.alpha_at(games_done)  # the "optimiser": plain SGD on the TD error
        if cfg.start_positions:  # a resume checks that the games still open from the same list
            extra["start_positions_sha256"] = start_positions_sha256(game, cfg.start_positions)
        if rng is not None:
            extra["rng"] = _rng_state(rng)
        if td is not None:
            td.materialise()
            extra["traces"] = [torch.from_numpy(e.copy()) for e in td.traces]
            if td.race is not None:
                extra["race_traces"] = [torch.from_numpy(e.copy()) for e in td.race.traces]
    if net.race is not None:
        extra["race_model"] = {k: v.detach().clone() for k, v in net.race.state_dict().items()}
    model = {k: v.detach().clone() for k, v in net.state_dict().items()}
    return checkpoints.save(
        path, kind=KIND, game=game.name, model=model, config=asdict(cfg), step=games_done,
        encoding=ENCODING, game_options=game.options, extra=extra,
    )  # fmt: skip


def load_checkpoint(path: str | Path, game: Game) -> tuple[TDNetwork, Head, TDConfig, dict[str, Any]]:
    """(network, head, config, payload) from a td checkpoint; CheckpointError if it does not fit `game`."""
    payload = checkpoints.load(path, kind=KIND, game=game.name)
    try:
        cfg = TDConfig.from_dict(payload["config"])
        cfg.check()
    except (KeyError, TypeError, ValueError) as e:
        raise checkpoints.CheckpointError(f"{path}: bad td config in checkpoint ({e})") from None
    if payload.get("encoding") != ENCODING:
        raise checkpoints.CheckpointError(
            f"{path} uses observation encoding {payload.get('encoding')}, this code reads {ENCODING}"
        )
    trained = checkpoints.trained_game(path, game, payload.get("game_options") or {})
    head = Head(cfg.outputs, trained.max_payoff)
    net = TDNetwork(input_size(trained), cfg.hidden, head.n, cfg.activation)
    try:
        net.load_state_dict(payload["model"])
    except (RuntimeError, KeyError, TypeError) as e:
        first = str(e).strip().splitlines()[0]
        raise checkpoints.CheckpointError(f"{path}: network does not fit {game.name} {net.sizes} ({first})") from None
    net.encoder = trained
    race_model = (payload.get("extra") or {}).get("race_model")
    if race_model is not None:
        net.race = TDNetwork(input_size(trained), cfg.hidden, head.n, cfg.activation)
        try:
            net.race.load_state_dict(race_model)
        except (RuntimeError, KeyError, TypeError) as e:
            first = str(e).strip().splitlines()[0]
            raise checkpoints.CheckpointError(f"{path}: its race network does not fit ({first})") from None
        net.race.encoder = trained
    return net, head, cfg, payload


def export_network(src: str | Path, dest: str | Path, game: Game, play_defaults: str = "") -> Path:
    """Write `src`'s network, config and counts without traces or generator state (the shipped form).

    `play_defaults` ("ply=2,exact=true") are td agent options stored with it: `td:DEST` plays with them
    unless its spec says otherwise (AgentSpecError for options the agent does not take).
    """
    defaults = parse_play_defaults(play_defaults)
    net, _, cfg, payload = load_checkpoint(src, game)
    steps, turns = int(payload["step"]), int(payload["extra"].get("turns", 0))
    trained = net.encoder or game  # its own game's options (features), whatever game it is exported for
    return save_checkpoint(dest, trained, net, cfg, steps, turns, slim=True, play_defaults=defaults)


def ensemble_networks(
    sources: Sequence[str | Path], dest: str | Path, game: Game, play_defaults: str = "",
    weights: Sequence[float] | None = None,
) -> Path:  # fmt: skip
    """Write one network averaging the td networks' output logits (`ensemble`), in the shipped form.

    Members trained on different observations of one game (backgammon's features none / hand / extended)
    read the widest, the narrower ones with its extra units at zero weight (checked: `check_extends`). The
    heads must match. Its game and turn counts are the members' sums: the self-play behind it.
    """
    defaults = parse_play_defaults(play_defaults)
    if len(sources) < 2:
        raise ValueError(f"an ensemble needs at least two td networks, got {len(sources)}")
    loaded = [(path, *load_checkpoint(path, game)) for path in sources]
    for path, _, _, cfg, _ in loaded[1:]:
        if cfg.outputs != loaded[0][3].outputs:
            raise checkpoints.CheckpointError(
                f"{path} has outputs={cfg.outputs!r}, {loaded[0][0]} has {loaded[0][3].outputs!r}: an ensemble needs one head"
            )
    widest = max(loaded, key=lambda t: input_size(t[1].encoder or game))
    encoder = widest[1].encoder or game
    nets = []
    for path, net, *_ in loaded:
        trained = net.encoder or game
        if trained.options != encoder.options:
            check_extends(trained, encoder, path)
            net = with_inputs(net, input_size(encoder))
            net.encoder = encoder
        nets.append(net)
    try:
        merged = ensemble(nets, weights)
    except ValueError as e:
        raise checkpoints.CheckpointError(f"{', '.join(map(str, sources))}: {e}") from None
    cfg = replace(widest[3], hidden=merged.sizes[1:-1], race_net=merged.race is not None)
    games_done = sum(int(payload["step"]) for *_, payload in loaded)
    turns = sum(int(payload.get("extra", {}).get("turns", 0)) for *_, payload in loaded)
    return save_checkpoint(dest, encoder, merged, cfg, games_done, turns, slim=True, play_defaults=defaults)


def _network_for(path: str | Path, game: Game, cfg: TDConfig, widen: bool) -> tuple[TDNetwork, Head, dict[str, Any]]:
    """(net, head, payload) of a checkpoint, fitted to `cfg`: the architecture must match (`widen`: or be narrower)."""
    net, head, saved, payload = load_checkpoint(path, game)
    for name in ("activation", "outputs") if widen else ("hidden", "activation", "outputs"):
        if getattr(saved, name) != getattr(cfg, name):
            raise checkpoints.CheckpointError(
                f"{path} has {name}={getattr(saved, name)!r}, the config asks for {getattr(cfg, name)!r}"
            )
    if list(saved.hidden) != list(cfg.hidden):
        try:
            net = widened(net, cfg.hidden, np.random.default_rng(cfg.seed))
        except ValueError as e:
            raise checkpoints.CheckpointError(f"{path} has hidden={list(saved.hidden)}: {e}") from None
    if net.race is not None and not cfg.race_net:
        raise checkpoints.CheckpointError(f"{path} has a race network; the config asks for none (race_net = false)")
    if cfg.race_net and net.race is None:  # the run adds one: it starts as the contact network
        net.race = copy_as_race(net)
    return net, head, payload


def fork_network(path: str | Path, game: Game, cfg: TDConfig) -> tuple[TDNetwork, Head, int, int]:
    """A new run's start from a td checkpoint: (net, head, games, turns) — its network, widened to cfg.hidden if wider.

    The head and activation must match; wider hidden layers keep the function (`widened`, seeded by cfg.seed).
    A network trained with fewer observation units than `game` has (backgammon's features=hand for
    features=extended) gets the new ones with zero weights, where `game`'s observation starts with its own.
    """
    net, head, payload = _network_for(path, game, cfg, widen=True)
    if net.encoder is not None and net.encoder.options != game.options:
        check_extends(net.encoder, game, path)
        net = with_inputs(net, input_size(game))
        net.encoder = game
    return net, head, int(payload["step"]), int(payload.get("extra", {}).get("turns", 0))


def check_extends(trained: Game, game: Game, path: str | Path, samples: int = 4) -> None:
    """CheckpointError unless `game`'s observations begin with `trained`'s (checked on states of random play)."""
    small, large = input_size(trained), input_size(game)
    ok = large > small and type(trained) is type(game) and trained.max_payoff == game.max_payoff
    rng = random.Random(0)
    for _ in range(samples if ok else 0):
        states, state = [], game.initial_state()
        while not state.is_terminal():
            outcomes = state.chance_outcomes() if state.is_chance() else None
            state = state.apply(rng.choice([o for o, _ in outcomes]) if outcomes else rng.choice(state.legal_actions()))
            states.append(state)
        for player in range(game.num_players):
            if not np.array_equal(game.observations(states, player)[:, :small], trained.observations(states, player)):
                ok = False
    if not ok:
        raise checkpoints.CheckpointError(
            f"{path} was trained on {trained!r} ({small} inputs); a run of {game!r} ({large}) can start from it "
            "only if that game's observation extends its own (backgammon: features none -> hand -> extended)"
        )


def _check_start_positions(path: str | Path, cfg: TDConfig, payload: dict[str, Any]) -> None:
    """A resumed run whose start_positions file changed under the same name would silently open other games."""
    saved = payload.get("extra", {}).get("start_positions_sha256")
    listed = cfg.start_positions
    if not saved or not listed or listed != payload.get("config", {}).get("start_positions"):
        return  # no list then, or a new one named on purpose (`--set start_positions=OTHER`)
    try:
        now = hashlib.sha256(Path(listed).read_bytes()).hexdigest()
    except OSError as e:
        raise ValueError(f"start_positions: cannot read {listed} ({e.__class__.__name__})") from None
    if now != saved:
        raise ValueError(
            f"start_positions: {listed} has changed since {path} was written (sha256 {saved[:12]}… then, {now[:12]}… "
            "now): restore it to resume this run, or give the new list under another name to change it on purpose"
        )


def restore_run(
    path: str | Path, game: Game, cfg: TDConfig
) -> tuple[TDNetwork, Head, TDLambda, random.Random, int, int]:
    """Everything to continue a run exactly: (net, head, td, rng, games, turns); the architecture must match."""
    net, head, payload = _network_for(path, game, cfg, widen=False)
    extra = payload.get("extra", {})
    _check_start_positions(path, cfg, payload)
    td = TDLambda(net, head, cfg.lam, cfg.gamma)
    for e, saved_e in zip(td.traces, extra.get("traces", []), strict=False):
        e[...] = saved_e.numpy()
    if td.race is not None:
        for e, saved_e in zip(td.race.traces, extra.get("race_traces", []), strict=False):
            e[...] = saved_e.numpy()
    rng = random.Random(cfg.seed)
    if "rng" in extra:
        _set_rng_state(rng, extra["rng"])
    return net, head, td, rng, int(payload["step"]), int(extra.get("turns", 0))
