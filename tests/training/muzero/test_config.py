"""The config: the shipped TOML files load, bad keys and values are one-line errors, resuming keeps the net."""

from pathlib import Path

import pytest

from training.muzero.config import MuZeroConfig, check_resumable, load_config, to_toml

CONFIGS = sorted(Path("configs").glob("muzero-*.toml"))


def test_every_shipped_config_loads_and_names_its_game():
    assert {p.stem for p in CONFIGS} >= {"muzero-tictactoe", "muzero-checkers", "muzero-backgammon"}
    for path in CONFIGS:
        assert path.stem == f"muzero-{load_config(path).game}"


def test_config_round_trips_and_rejects_bad_keys_and_values(tmp_path):
    cfg = load_config("configs/muzero-tictactoe.toml", ["mcts.sims=7"])
    (tmp_path / "c.toml").write_text(to_toml(cfg))
    assert load_config(tmp_path / "c.toml") == cfg and cfg.mcts.sims == 7
    with pytest.raises(ValueError, match=r"unknown config keys \[mcts\] \['mcts.simz'\]"):
        MuZeroConfig().with_overrides(["mcts.simz=3"])
    with pytest.raises(ValueError, match="'train.unroll' must be a int"):
        MuZeroConfig().with_overrides(["train.unroll=1.5"])
    with pytest.raises(ValueError, match="eval.games must be even"):
        load_config(None, ["eval.games=3"])


def test_resuming_refuses_another_network_shape():
    with pytest.raises(ValueError, match="cannot resume: the run has net.codebook_size = 8, the new config says 4"):
        check_resumable(MuZeroConfig(), MuZeroConfig().with_overrides(["net.codebook_size=4"]))
    check_resumable(MuZeroConfig(), MuZeroConfig().with_overrides(["mcts.sims=3"]))
