"""benchmarks/td_recipe.py: the shipped network's recipe as one run, in chunks, each step done once."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from games.spec import make_game
from training.td import load_checkpoint
from training.td.agent import parse_play_defaults

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "td_recipe.py"
_spec = importlib.util.spec_from_file_location("td_recipe", _PATH)
td_recipe = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(td_recipe)

TINY = """
game = "backgammon,features=extended"
set = ["workers=1", "hidden=[8]", "eval_every=10", "eval_games=2", 'eval_opponents=["pubeval"]', 'outputs="levels"']

[[phase]]
games = 10

[[phase]]
games = 20
set = ["alpha=0.02", "alpha_halflife=0"]

[distill]
positions = 12
seeds = [1, 2]
fit = "0.001:1"
args = ["--candidates", "2", "--within", "0.1", "--centred", "--optimizer", "adam", "--batch", "8"]

[export]
play_defaults = "ply=0,exact=true"

[final]
opponents = ["pubeval"]
games = 2
"""


def _main(monkeypatch, *args):
    monkeypatch.setattr(sys, "argv", ["td_recipe.py", *args])
    td_recipe.main()


def test_the_recipe_runs_in_chunks_and_does_each_step_once(tmp_path, monkeypatch, capsys):
    recipe, run = tmp_path / "tiny.toml", tmp_path / "run"
    recipe.write_text(TINY)
    _main(monkeypatch, "--recipe", str(recipe), "--out", str(run), "--until", "10")
    assert td_recipe.games_done(run) == 10 and not (run / "distill").exists()
    assert "trained to 10 games" in capsys.readouterr().out
    _main(monkeypatch, "--recipe", str(recipe), "--out", str(run), "--workers", "1")
    assert td_recipe.games_done(run) == 20
    assert "alpha = 0.02" in (run / "config.toml").read_text()  # phase 2's overrides
    steps = json.loads((run / "recipe.json").read_text())
    assert set(steps) == {"train-1", "train-2", "targets", "fit", "final"}
    assert all(s["cpu_s"] > 0 for s in steps.values())
    assert sorted(f.name for f in (run / "distill").iterdir()) == [
        "distilled-a0.001-e1.pt", "targets-s1.npz", "targets-s2.npz"
    ]  # fmt: skip
    _, _, _, payload = load_checkpoint(run / "td-recipe.pt", make_game("backgammon,features=extended"))
    assert payload["extra"]["play_defaults"] == {"ply": 0, "exact": True} and payload["step"] == 20
    final = json.loads((run / "final.json").read_text())
    assert final["pubeval"]["games"] == 2 and -3 <= final["pubeval"]["ppg"] <= 3
    assert (run / "recipe.png").stat().st_size > 0
    _main(monkeypatch, "--recipe", str(recipe), "--out", str(run))
    assert json.loads((run / "recipe.json").read_text()) == steps  # nothing ran again


def test_a_recipe_without_phases_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('game = "backgammon"\n[[phase]]\ngames = 20\n[[phase]]\ngames = 10\n')
    with pytest.raises(SystemExit) as e:
        _main(monkeypatch, "--recipe", str(bad), "--out", str(tmp_path / "run"))
    assert e.value.code == 2
    assert "phase game counts [20, 10] must be positive and increasing" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_the_shipped_recipe_exports_with_td_builtins_play_defaults():
    recipe = td_recipe.load_recipe(td_recipe.ROOT / "configs" / "td-backgammon-recipe.toml")
    assert [p["games"] for p in recipe["phase"]] == [225000, 300000, 400000]
    game = make_game(recipe["game"])
    _, _, _, shipped = load_checkpoint(td_recipe.ROOT / "training" / "data" / "td-backgammon.pt", game)
    assert parse_play_defaults(recipe["export"]["play_defaults"], game) == shipped["extra"]["play_defaults"]
