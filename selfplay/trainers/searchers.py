"""The config of a search-based learner's run (AlphaZero, Stochastic MuZero) from its command line, one way for both.

The game is a spec ("backgammon,features=hand"): `--game` may name the config's game bare (keeping the config's
options) or with options (which replace them); a resumed run must be for the same game and options.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from games.spec import GameSpec
from training import config


def same_game(flag: str, configured: str) -> bool:
    """Whether `--game FLAG` names the configured game: the same game, and the same options where FLAG gives any."""
    given, have = GameSpec.parse(flag), GameSpec.parse(configured)
    return given.name == have.name and (not given.options or given == have)


def build_config(
    args: argparse.Namespace,
    cls: type,
    default_config: Callable[[str], Path | None],
    flags: dict[str, Any] | None = None,
) -> Any:
    """The run's `cls` config, resolved in the order of config.PRECEDENCE (`flags`: extra field flags); checked."""
    saved = Path(args.out) / "config.toml"
    resuming = args.resume and saved.is_file()
    layers = [config.load_toml(saved)] if resuming else []
    path = args.config or (
        None if resuming else default_config(GameSpec.parse(args.game).name if args.game else cls.game)
    )
    if path is not None:
        layers.append(config.load_toml(path))
        configured = layers[-1].get("game", cls.game)
        if args.game and args.config and GameSpec.parse(args.game).name != GameSpec.parse(configured).name:
            raise ValueError(f"{args.config} is a config for {configured!r}, not --game {args.game!r}")
    values = {**config.flag_values(args), **(flags or {})}
    if args.game and not resuming and (GameSpec.parse(args.game).options or path is None):
        values["game"] = args.game  # a bare name keeps the config's game options (features=hand)
    cfg = cls.from_dict(config.resolve(cls, layers, values, args.set))
    if args.game and not same_game(args.game, cfg.game):
        raise ValueError(f"the run in {args.out} is for {cfg.game!r}, not --game {args.game!r}")
    cfg.check()
    return cfg


__all__ = ["build_config", "same_game"]
