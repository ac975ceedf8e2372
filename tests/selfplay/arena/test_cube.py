"""The arena with the doubling cube: money sessions (points per game ± SE), --match N (results are match wins)."""

import math

import pytest

from selfplay.arena.stats import points_per_game
from selfplay.arena.store import Store
from selfplay.cli import main


def test_points_per_game_and_its_standard_error_over_pair_means():
    # pairs (0, 1), (2, 3): pair means (2 + -1) / 2 = 0.5 and (4 + 0) / 2 = 2; sd = 1.0607, se = sd / sqrt(2) = 0.75
    mean, se = points_per_game([2.0, -1.0, 4.0, 0.0], [0, 0, 1, 1])
    assert mean == pytest.approx(1.25) and se == pytest.approx(0.75)
    # without pairs: over the games, sd = 2.2174, se = sd / 2
    mean, se = points_per_game([2.0, -1.0, 4.0, 0.0])
    assert se == pytest.approx(math.sqrt(((0.75**2) + (2.25**2) + (2.75**2) + (1.25**2)) / 3) / 2)
    assert math.isnan(points_per_game([1.0])[1])


def test_a_money_session_reports_points_per_game_and_is_rated_apart(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    argv = ["--agents", "random", "pubeval", "--games", "2", "--db", db, "--no-progress"]
    assert main(["arena", "--game", "backgammon,cube=money", *argv]) == 0
    out = capsys.readouterr().out
    assert out.startswith("backgammon,cube=money,jacoby=true,beavers=true: 1 pairings x 2 games")
    assert "ppg " in out
    assert main(["arena", "--game", "backgammon", *argv]) == 0  # the same schedule, cubeless: a new game
    with Store(db, readonly=True) as store:
        assert store.game_names() == ["backgammon", "backgammon,cube=money,jacoby=true,beavers=true"]
        assert len(store.games(game="backgammon")) == 2


def test_match_play_stores_one_record_per_match_with_the_final_score(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    assert main(["arena", "--game", "backgammon", "--match", "3", "--agents", "random", "pubeval", "--games", "2",
                 "--db", db, "--no-progress"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "backgammon,match=3: 1 pairings x 2 3-point matches" in out and "ppg" not in out
    with Store(db, readonly=True) as store:
        matches = store.games(game="backgammon,match=3")
    assert len(matches) == 2
    for m in matches:
        assert sorted(m.payoffs) == [-1.0, 1.0] and max(m.final_score) >= 3  # a match win is worth 1
        winner = 0 if m.payoffs[0] > 0 else 1
        assert m.final_score[winner] >= 3 > m.final_score[1 - winner]
        assert m.game_options == {"scoring": "gammons", "match": 3}


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--game", "tictactoe", "--match", "7"], "--match: tictactoe has no match play"),
        (["--game", "backgammon,cube=money", "--match", "7"], "not both"),
        (["--game", "backgammon,match=5", "--match", "7"], "--match 7 contradicts --game backgammon,match=5"),
        (["--game", "backgammon", "--match", "0"], "--match must be a match length >= 1"),
    ],
)
def test_match_flag_mistakes_are_one_line(tmp_path, capsys, argv, words):
    assert main(["arena", *argv, "--agents", "random", "pubeval", "--db", str(tmp_path / "a.sqlite")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.sqlite").exists()  # refused before anything is written
