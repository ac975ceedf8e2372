"""`selfplay train td --config RECIPE` (training/td/recipe.py): td:builtin's recipe as one run, in chunks, each step
done once; the toy recipe (tests/selfplay/data/td-recipe-tiny.toml) runs every step in seconds."""

from __future__ import annotations

import json
from pathlib import Path

from games.backgammon import START_POSITION_ID
from games.spec import make_game
from selfplay.agents import make_agent
from selfplay.cli import main
from training.td import BUILTIN, load_checkpoint
from training.td.agent import parse_play_defaults
from training.td.recipe import games_done, load_recipe

ROOT = Path(__file__).resolve().parents[2]
TINY = Path(__file__).parent / "data" / "td-recipe-tiny.toml"
GAME = "backgammon,features=extended"


def _recipe(run: Path, *more: str) -> list[str]:
    return ["train", "td", "--config", str(TINY), "--out", str(run), "--no-progress", *more]


def test_the_recipe_runs_in_chunks_resumes_and_does_each_step_once(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(_recipe(run, "--games", "10")) == 0  # a chunk: phase 1 only
    assert games_done(run) == 10 and not (run / "distill").exists()
    assert "trained to 10 games" in capsys.readouterr().out
    first_rows = (run / "metrics.jsonl").read_text()
    first_checkpoint = (run / "checkpoints" / "iter-00000010.pt").read_bytes()
    first_steps = json.loads((run / "recipe.json").read_text())
    assert set(first_steps) == {"train-1"}

    assert main(_recipe(run)) == 2  # a new run refuses the folder
    assert "already holds a run: pass --resume" in capsys.readouterr().err

    assert main(_recipe(run, "--resume")) == 0  # the rest: phase 2, distillation, export, final matches
    assert games_done(run) == 20
    assert (run / "metrics.jsonl").read_text().startswith(first_rows)  # resumed, not restarted
    assert [json.loads(line)["games"] for line in (run / "metrics.jsonl").read_text().splitlines()] == [0, 10, 20]
    assert (run / "checkpoints" / "iter-00000010.pt").read_bytes() == first_checkpoint
    assert "alpha = 0.02" in (run / "config.toml").read_text()  # phase 2's overrides
    steps = json.loads((run / "recipe.json").read_text())
    assert set(steps) == {"train-1", "train-2", "targets", "fit", "final"}
    assert steps["train-1"] == first_steps["train-1"]  # phase 1 not run again
    assert all(s["cpu_s"] > 0 for s in steps.values())
    assert sorted(f.name for f in (run / "distill").iterdir()) == ["distilled-a0.001-e1.pt", "targets-s1.npz"]

    product = run / "td-recipe.pt"
    game = make_game(GAME)
    _, _, _, payload = load_checkpoint(product, game)
    assert payload["extra"]["play_defaults"] == {"ply": 0, "exact": True} and payload["step"] == 20
    backgammon = make_game("backgammon")
    agent = make_agent(f"td:{product}", backgammon, seed=0)  # the product plays as a td: agent
    state = backgammon.from_position_id(START_POSITION_ID, dice=(3, 1))
    assert list(agent.choose_turn(state)) in [list(p.actions) for p in state.plays()]
    final = json.loads((run / "final.json").read_text())
    assert final["pubeval"]["games"] == 2 and -3 <= final["pubeval"]["ppg"] <= 3
    assert (run / "recipe.png").stat().st_size > 0
    assert f"td:{product} plays as td:builtin would" in capsys.readouterr().out

    assert main(_recipe(run, "--resume")) == 0
    assert json.loads((run / "recipe.json").read_text()) == steps  # nothing ran again
    curve = tmp_path / "curve.png"
    assert main(_recipe(run, "--plot-only", "--plot", str(curve))) == 0  # draws, runs nothing (no --resume needed)
    assert curve.stat().st_size > 0 and json.loads((run / "recipe.json").read_text()) == steps


def test_a_recipe_with_bad_phases_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('game = "backgammon"\n[[phase]]\ngames = 20\n[[phase]]\ngames = 10\n')
    assert main(["train", "td", "--config", str(bad), "--out", str(tmp_path / "run")]) == 2
    assert "phase game counts [20, 10] must be positive and increasing" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_a_recipe_refuses_config_flags_it_would_ignore(tmp_path, capsys):
    assert main(_recipe(tmp_path / "run", "--alpha", "0.5", "--export", "x.pt")) == 2
    assert "--alpha, --export: a recipe" in capsys.readouterr().err
    assert main(["train", "td", "--out", str(tmp_path / "run"), "--plot-only"]) == 2
    assert "give --config RECIPE" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_the_shipped_recipe_exports_with_td_builtins_play_defaults():
    recipe = load_recipe(ROOT / "configs" / "td-backgammon-recipe.toml")
    assert [p.games for p in recipe.phases] == [225000, 300000, 400000]
    assert recipe.config is not None and recipe.config.is_file()
    assert recipe.distill.candidates == 4 and recipe.distill.centred and recipe.distill.optimizer == "adam"
    game = make_game(recipe.game)
    _, _, _, shipped = load_checkpoint(BUILTIN, game)
    assert parse_play_defaults(recipe.play_defaults, game) == shipped["extra"]["play_defaults"]
