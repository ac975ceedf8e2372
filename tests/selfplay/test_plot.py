"""`selfplay plot`: learning curves of every learner's metrics.jsonl, nested keys reached by dots."""

import json

import pytest

from selfplay.cli import main
from selfplay.commands.plot import choose_keys, read_metrics

# Two rows as the AlphaZero loop writes them: the initial network (no self-play yet), then iteration 1.
AZ_ROWS = [
    {"iteration": 0, "best_iteration": 0, "eval": {"random": {"w": 4, "d": 2, "l": 14, "score": 0.25}, "elo": -80.0}},
    {
        "iteration": 1,
        "selfplay": {"games": 200, "decisions_per_s": 310.0},
        "train": {"steps": 150, "loss_value": 0.41, "loss_policy": 1.9},
        "eval": {"random": {"w": 12, "d": 2, "l": 6, "score": 0.65}, "elo": 60.5, "elo_ci95": 40.0},
        "best_iteration": 1,
    },
]
TD_ROWS = [{"games": 0, "minimax_score": 0.1, "random_score": 0.4, "score": 0.25, "turns_per_s": 0.0},
           {"games": 1000, "minimax_score": 0.3, "random_score": 0.8, "score": 0.55, "turns_per_s": 6000.0}]  # fmt: skip


def write(tmp_path, rows):
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return tmp_path / "metrics.jsonl"


def test_plot_draws_alphazero_runs_by_iteration_with_score_elo_and_loss_panels(tmp_path, capsys):
    """Issue 16.11: AlphaZero's nested metrics are reachable; every AlphaZero run plots."""
    x, panels = choose_keys(read_metrics(write(tmp_path, AZ_ROWS)), None, None)
    assert x == "iteration"
    assert dict(panels) == {
        "score": ["eval.random.score"],
        "Elo": ["eval.elo"],
        "loss": ["train.loss_value", "train.loss_policy"],
    }
    assert main(["plot", str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip() == f"plot: {tmp_path / 'curve.png'}"
    assert (tmp_path / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_live_runs_half_written_last_row_is_left_out(tmp_path):
    path = write(tmp_path, TD_ROWS)
    with path.open("a") as f:
        f.write('{"games": 99, "score"')  # the trainer is writing this row right now
    assert [r["games"] for r in read_metrics(path)] == [r["games"] for r in TD_ROWS]


def test_plot_draws_td_runs_by_games_and_takes_dotted_y(tmp_path):
    x, panels = choose_keys(read_metrics(write(tmp_path, TD_ROWS)), None, None)
    assert x == "games" and panels == [("score", ["minimax_score", "random_score", "score"])]
    x, panels = choose_keys(read_metrics(write(tmp_path, AZ_ROWS)), None, ["eval.*.score", "selfplay.games"])
    assert panels == [("value", ["eval.random.score", "selfplay.games"])]


def test_plot_out_is_the_file_written_and_a_folder_is_refused(tmp_path, capsys):
    """Issue 16.13: --out DIR is refused (it used to print DIR and write DIR.png); no temp files left."""
    write(tmp_path, TD_ROWS)
    (tmp_path / "plots").mkdir()
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "plots")]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "none" / "c.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "c.png")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.png", "metrics.jsonl", "plots"]


@pytest.mark.parametrize("text", ["not json\n", "[1, 2]\n", "", 'not json\n{"games": 1}\n'])
def test_plot_of_a_bad_metrics_file_is_one_line(tmp_path, capsys, text):
    (tmp_path / "metrics.jsonl").write_text(text)
    assert main(["plot", str(tmp_path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_backgammon_td_runs_get_a_ppg_panel_and_no_match_counts_as_losses(tmp_path):
    rows = [
        {"games": g, "pubeval_win": w, "pubeval_loss": 1 - w, "pubeval_score": w, "pubeval_ppg": p,
         "pubeval_losses_p0": 40, "pubeval_losses_p1": 41, "score": w}
        for g, w, p in ((0, 0.02, -2.2), (25000, 0.57, 0.21))
    ]  # fmt: skip
    x, panels = choose_keys(read_metrics(write(tmp_path, rows)), None, None)
    assert x == "games"
    assert dict(panels) == {"score": ["pubeval_score", "score"], "points per game": ["pubeval_ppg"]}
