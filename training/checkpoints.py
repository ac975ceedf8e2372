"""Checkpoints: one format for every learner, written atomically, loaded with weights_only=True.

A checkpoint is a dict of plain data and tensors:
    {"format": "selfplay-checkpoint", "version": 1, "kind": "td" | "alphazero" | ...,
     "game": "backgammon", "game_options": {...}, "encoding": <observation encoding version>,
     "step": <games / iterations done>, "config": {...}, "model": state_dict,
     "git_revision": "...", "extra": {...}  # optimiser, traces, RNG state, ...}
`save` writes to a temporary file in the same folder and renames it over the target, so a
crash never leaves half a checkpoint. `load` turns every way a file can be wrong into a
one-line `CheckpointError` naming the file and what was expected.
"""

from __future__ import annotations

import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Any

import torch

from games import Game
from games import make as make_game
from games.spec import GameSpec
from training.run import atomic_target

FORMAT = "selfplay-checkpoint"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable, or for something else."""


def git_revision() -> str:
    """The code's git revision (with '-dirty' for uncommitted changes), or 'unknown'."""
    root = Path(__file__).resolve().parents[1]
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5
        ).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, timeout=5)
        return (rev + ("-dirty" if dirty.stdout.strip() else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def save(
    path: str | Path,
    *,
    kind: str,
    game: str,
    model: dict[str, torch.Tensor],
    config: dict[str, Any],
    step: int,
    encoding: int = 1,
    game_options: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write a checkpoint atomically (temp file + rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "game": game,
        "game_options": dict(game_options or {}),
        "encoding": encoding,
        "step": int(step),
        "config": config,
        "model": model,
        "git_revision": git_revision(),
        "extra": dict(extra or {}),
    }
    with atomic_target(path) as tmp, open(tmp, "wb") as f:  # fsync, umask file mode, rename
        torch.save(payload, f)
    return path


def load(path: str | Path, kind: str | None = None, game: str | None = None) -> dict[str, Any]:
    """Read a checkpoint with weights_only=True; CheckpointError if it is not the expected one."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint file at {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # the weights-only unpickler fails on foreign bytes with any error (KeyError, IndexError, ...)
        raise CheckpointError(f"not a selfplay checkpoint: {path}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"not a selfplay checkpoint: {path} (a torch file of something else)")
    if payload.get("version", 0) > VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {payload['version']}; this selfplay reads up to {VERSION}"
        )
    if kind is not None and payload.get("kind") != kind:
        raise CheckpointError(f"{path} is a {payload.get('kind')!r} checkpoint, expected {kind!r}")
    if game is not None and payload.get("game") != game:
        raise CheckpointError(f"{path} is a checkpoint for {payload.get('game')!r}, not {game!r}")
    return payload


def load_weights(net: Any, model: dict[str, Any], path: str | Path) -> None:
    """`net.load_state_dict(model)`; CheckpointError (one line) when the weights do not fit the network."""
    try:
        net.load_state_dict(model)
    except RuntimeError as e:
        raise CheckpointError(
            f"{path}: weights do not fit the network of its config ({str(e).splitlines()[0]})"
        ) from None


def trained_game(path: str | Path, game: Game, options: dict[str, Any]) -> Game:
    """The game a checkpoint's network was trained on (its `game_options`), which encodes its inputs: `game` or a relative.

    A cubeless network plays the cube games of the same scoring (its outputs stay cubeless; the cube
    decisions are the agent's), and a network trained with an observation option (backgammon's hand
    features) plays the game without it: the trained game encodes the states of either.
    """
    if options == game.options:
        return game
    try:
        trained = make_game(game.name, **options)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: bad game options {options} ({e})") from None
    scoring_differs = trained.options.get("scoring") != game.options.get("scoring")
    if trained.cube is not None or (game.cube is not None and scoring_differs):
        raise CheckpointError(f"{path} was trained for {trained!r}; it plays that game or its cube games, not {game!r}")
    return trained


@lru_cache(maxsize=64)  # a run saves a checkpoint or three per iteration, always of the same game
def game_fields(spec: str) -> dict[str, Any]:
    """{"game": name, "game_options": resolved options} of a game spec ("backgammon,features=hand"), for `save`."""
    game = GameSpec.parse(spec).make()
    return {"game": game.name, "game_options": dict(game.options)}
