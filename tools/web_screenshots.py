"""Screenshots of `selfplay serve`'s views for README and docs/img/ (headless Debian Chromium, Selenium).

    .venv/bin/python tools/web_screenshots.py --out docs/img

Serves the app over a fresh arena database (a few tic-tac-toe and backgammon games), plays into the
positions shown (seeded: the same pictures each run, up to the agents' own timing) and writes
web-play-backgammon.png, web-play-checkers.png, web-play-tictactoe.png, web-watch.png, web-arena.png and
web-replay.png.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_game
from selfplay.arena.store import Store
from selfplay.web.server import serving


def arena_db(path: Path) -> None:
    """Tic-tac-toe games (minimax, mcts, random) and two backgammon games (pubeval, random), stored."""
    ttt = games.make("tictactoe")
    bg = games.make("backgammon")
    with Store(path) as store:
        for seed in range(12):
            names = [("minimax", "random"), ("mcts:sims=50", "random"), ("minimax", "mcts:sims=50")][seed % 3]
            pair = [make_agent(n, ttt, seed=seed) for n in names]
            store.record(play_game(ttt, pair if seed % 2 else pair[::-1], seed=seed))
        for seed in range(2):
            pair = [make_agent(n, bg, seed=seed) for n in ("pubeval", "random")]
            store.record(play_game(bg, pair if seed % 2 else pair[::-1], seed=seed))


def browser(profile: Path):
    """Headless Chromium at 1280x860 (a closed network: no background connections)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "chromium"
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1280,860", "--hide-scrollbars", f"--user-data-dir={profile}"):  # fmt: skip
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "chromedriver"), options=options)


def until(driver, script: str, timeout: float = 60) -> None:
    """Wait until the JavaScript expression `script` is true in the page."""
    end = time.monotonic() + timeout
    while not driver.execute_script(f"return !!({script})"):
        if time.monotonic() > end:
            raise RuntimeError(f"the page never reached: {script}")
        time.sleep(0.1)


SETTLED = "document.getElementById('board').dataset.busy === 'false' && document.getElementById('board').dataset.phase !== 'agent'"


def new_game(driver, url: str, game: str, opponent: str, seed: int, start: str = "") -> None:
    """Fill the play form, press New game, wait until the person is to move."""
    from selenium.webdriver.common.by import By

    driver.get(f"{url}/#play")
    driver.refresh()
    until(driver, "document.querySelectorAll('#play-game-select option').length")
    for box, text in (
        ("play-game", game),
        ("play-opponent", opponent),
        ("play-seed", str(seed)),
        ("play-start", start),
    ):
        element = driver.find_element(By.ID, box)
        element.clear()
        element.send_keys(text)
    old = driver.execute_script("const s = window.selfplayPage.play.session; return s && s.id")
    driver.find_element(By.ID, "btn-new").click()
    until(driver, f"window.selfplayPage.play.session && window.selfplayPage.play.session.id !== {json.dumps(old)}")
    until(driver, SETTLED)


def main() -> int:
    """Write the screenshots."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="folder of the PNGs (default docs/img)")
    args = parser.parse_args()
    from selenium.webdriver.common.by import By

    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        arena_db(root / "arena.sqlite")
        (root / "saves").mkdir()
        with serving(root / "arena.sqlite", root / "saves") as url:
            driver = browser(root / "profile")
            try:
                # Backgammon: a few turns into a money game against pubeval, a checker picked up.
                new_game(driver, url, "backgammon,cube=money", "pubeval", seed=7)
                for _ in range(3):
                    session = driver.execute_script("return window.selfplayPage.play.session")
                    if session["phase"] == "over":
                        break
                    if session["cube_actions"]:
                        roll = [c for c in session["cube_actions"] if c["text"] in ("roll", "take")]
                        driver.find_element(By.ID, f"btn-{roll[0]['text']}").click()
                    else:
                        driver.find_element(By.ID, "btn-play-turn").click()
                    time.sleep(0.3)
                    until(driver, SETTLED)
                session = driver.execute_script("return window.selfplayPage.play.session")
                if session["cube_actions"]:
                    driver.find_element(By.ID, "btn-roll").click()
                    time.sleep(0.3)
                    until(driver, SETTLED)
                session = driver.execute_script("return window.selfplayPage.play.session")
                if session["turns"]:
                    first = [s for s in session["turns"][0]["steps"] if s][0][0]
                    driver.find_element(By.CSS_SELECTOR, f'#board [data-square="{first}"]').click()
                driver.save_screenshot(str(args.out / "web-play-backgammon.png"))
                # Checkers: a double jump to play.
                new_game(driver, url, "checkers", "alphabeta:depth=4", seed=1, start="B:W8,18,19,25:B15,16,1,2,3")
                driver.find_element(By.CSS_SELECTOR, '#board [data-square="15"]').click()
                driver.save_screenshot(str(args.out / "web-play-checkers.png"))
                # Tic-tac-toe against minimax, two moves in, with a hint.
                new_game(driver, url, "tictactoe", "minimax", seed=0)
                for cell in ("b2", "a3"):
                    driver.find_element(By.CSS_SELECTOR, f'#board [data-square="{cell}"]').click()
                    time.sleep(0.3)
                    until(driver, SETTLED)
                driver.find_element(By.ID, "btn-hint").click()
                time.sleep(1.0)
                driver.save_screenshot(str(args.out / "web-play-tictactoe.png"))
                # Watch: two agents, stepped.
                driver.get(f"{url}/#watch")
                driver.refresh()
                until(driver, "document.querySelectorAll('#watch-game-select option').length")
                element = driver.find_element(By.ID, "watch-game")
                element.clear()
                element.send_keys("backgammon")
                driver.execute_script("document.getElementById('watch-game').dispatchEvent(new Event('change'))")
                for box, text in (("watch-agent-a", "pubeval"), ("watch-agent-b", "td:builtin,ply=0"),
                                  ("watch-seed", "3"), ("watch-speed", "0")):  # fmt: skip
                    element = driver.find_element(By.ID, box)
                    element.clear()
                    element.send_keys(text)
                driver.find_element(By.ID, "btn-watch-start").click()
                time.sleep(3)
                driver.find_element(By.ID, "btn-watch-pause").click()
                time.sleep(1)
                driver.save_screenshot(str(args.out / "web-watch.png"))
                # Arena: ratings, plot, stored games (a taller window: the table is below the plot).
                driver.set_window_size(1280, 1500)
                driver.get(f"{url}/#arena")
                driver.refresh()
                until(driver, "document.querySelectorAll('.game-row').length")
                time.sleep(1.5)
                driver.save_screenshot(str(args.out / "web-arena.png"))
                # Replay with the analysis (the value curve below the board).
                driver.set_window_size(1280, 1150)
                driver.find_elements(By.CSS_SELECTOR, ".game-row")[1].click()
                until(driver, "document.querySelector('#replay-board svg')")
                driver.find_element(By.ID, "btn-analyse").click()
                until(driver, "document.getElementById('value-curve')")
                for _ in range(4):
                    driver.find_element(By.ID, "btn-next").click()
                time.sleep(0.5)
                driver.save_screenshot(str(args.out / "web-replay.png"))
            finally:
                driver.quit()
    for name in sorted(args.out.glob("web-*.png")):
        print(name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
