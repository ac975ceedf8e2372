"""The Arena view's head-to-head table (id pairs-table) in a real headless Chromium: one row per pair of agents,
with points per game only for a game worth points. Skipped with one line where no browser is installed."""

from __future__ import annotations

import math
import statistics

import pytest

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_game
from selfplay.arena.store import Store
from tests.selfplay.web.live import chromium


def ppg_text(points: list[float]) -> str:
    """'+2.500 ± 0.500': the mean and its standard error (sample deviation / √n), as the page writes them."""
    return f"{statistics.mean(points):+.3f} ± {statistics.stdev(points) / math.sqrt(len(points)):.3f}"


def test_the_arena_view_shows_each_pairs_head_to_head(tmp_path):
    server = pytest.importorskip("selfplay.web.server", reason="the web extra is not installed")
    ttt, bg = games.make("tictactoe"), games.make("backgammon")
    db = tmp_path / "arena.sqlite"
    plan = [(bg, "pubeval", "random")] * 2 + [(ttt, "minimax", "random")] * 2 + [(ttt, "minimax", "mcts:sims=20")] * 2
    with Store(db) as store:
        for seed, (game, x, y) in enumerate(plan):
            pair = [make_agent(x, game, seed=seed), make_agent(y, game, seed=seed)]
            store.record(play_game(game, pair if seed % 2 else pair[::-1], seed=seed))
    with Store(db, readonly=True) as store:
        stored = store.games()
    (tmp_path / "saves").mkdir()
    with server.serving(db, tmp_path / "saves") as url, chromium(tmp_path / "profile") as driver:
        from selenium.webdriver.common.by import By
        from selenium.webdriver.support.ui import Select, WebDriverWait

        def rows() -> list[list[str]]:  # read in one script: the table is redrawn when the game changes
            return driver.execute_script(
                "return [...document.querySelectorAll('#pairs-table tbody tr')]"
                ".map((r) => [...r.cells].map((c) => c.textContent))"
            )

        def heads() -> list[str]:
            return driver.execute_script(
                "return [...document.querySelectorAll('#pairs-table th')].map((h) => h.textContent)"
            )

        driver.get(f"{url}/#arena")
        wait = WebDriverWait(driver, 30, poll_frequency=0.1)
        wait.until(lambda d: rows())
        won = [max(g.payoffs) for g in stored if g.game == "backgammon"]  # pubeval's points in each game it won
        assert rows() == [["pubeval", "random", "2", "2", "0", "0", "100.0", ppg_text(won)]]
        assert any(points > 1 for points in won)  # a gammon: points per game is more than the score
        assert heads()[-1] == "ppg ± s.e."
        Select(driver.find_element(By.ID, "arena-game")).select_by_value("tictactoe")
        wait.until(lambda d: len(rows()) == 2)
        assert [r[:2] for r in rows()] == [["mcts:sims=20", "minimax"], ["minimax", "random"]]
        assert all(len(r) == 7 for r in rows()) and "ppg ± s.e." not in heads()  # tic-tac-toe has no points
        assert rows()[1][5] == "0"  # minimax never loses
