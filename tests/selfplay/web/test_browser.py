"""The board in a real browser: headless Debian Chromium, driven by Selenium, clicking `selfplay serve`'s page.

Each test plays as a person does — clicks on squares and buttons — and checks the result on the server's
side (the session the page holds) and on the board drawn. Positions are hand-picked (drawn below) so each
test reaches the rule it is about in one or two turns. Skipped with one line where no browser is installed.
"""

from __future__ import annotations

import time

import pytest

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_game
from selfplay.arena.store import Store
from tests.selfplay.web.live import chromium

TTT = games.make("tictactoe")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The app on a free port over a small arena database (4 tic-tac-toe games), and a saves folder."""
    root = tmp_path_factory.mktemp("site")
    db = root / "arena.sqlite"
    with Store(db) as store:
        for seed in range(4):
            pair = [make_agent("minimax", TTT, seed=seed), make_agent("random", TTT, seed=seed)]
            store.record(play_game(TTT, pair if seed % 2 else pair[::-1], seed=seed))
    (root / "saves").mkdir()
    server = pytest.importorskip("selfplay.web.server", reason="the web extra is not installed")
    with server.serving(db, root / "saves") as url:
        yield url


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """One headless Chromium for the module's tests (a fresh profile)."""
    with chromium(tmp_path_factory.mktemp("profile")) as driver:
        yield driver


class Page:
    """The page as a person uses it, plus a look at the session the page holds (for the checks)."""

    def __init__(self, driver, url: str):
        from selenium.webdriver.common.by import By
        from selenium.webdriver.support.ui import Select, WebDriverWait

        self.d, self.url, self.by, self.select, self.waiter = driver, url, By, Select, WebDriverWait

    def wait(self, condition, timeout: float = 60):
        """Wait until `condition(driver)` holds (polling every 0.1 s)."""
        return self.waiter(self.d, timeout, poll_frequency=0.1).until(condition)

    def css(self, selector: str):
        return self.d.find_element(self.by.CSS_SELECTOR, selector)

    def all(self, selector: str):
        return self.d.find_elements(self.by.CSS_SELECTOR, selector)

    def open(self, hash_: str) -> None:
        self.d.get(f"{self.url}/#{hash_}")
        self.d.refresh()  # a hash-only change on the same document does not reload it
        self.wait(lambda d: self.all("#play-game-select option"))

    def fill(self, element_id: str, text: str) -> None:
        box = self.css(f"#{element_id}")
        box.clear()
        box.send_keys(text)

    def new_game(self, game: str, opponent: str, seed: int, you: str = "first", start: str = "") -> dict:
        """Fill the play form and press New game; wait until the person is to move (or the game is over)."""
        self.open("play")
        self.fill("play-game", game)
        self.fill("play-opponent", opponent)
        self.select(self.css("#play-you")).select_by_value(you)
        self.fill("play-seed", str(seed))
        self.fill("play-start", start)
        before = self.session_id()
        self.css("#btn-new").click()
        self.wait(lambda d: self.session_id() not in (None, before))
        return self.settled()

    def session_id(self) -> str | None:
        return self.d.execute_script("const s = window.selfplayPage.play.session; return s ? s.id : null")

    def session(self) -> dict:
        """The Session JSON the page last received (docs/web.md)."""
        return self.d.execute_script("return window.selfplayPage.play.session")

    def settled(self, timeout: float = 90) -> dict:
        """Wait until nothing is in flight and no agent is to move; the session then."""
        self.wait(
            lambda d: d.execute_script(
                "const b = document.getElementById('board');"
                "return b.dataset.busy === 'false' && b.dataset.phase !== 'agent'"
            ),
            timeout,
        )
        return self.session()

    def answered(self, action) -> dict:
        """Do `action` (a click that sends a move) and wait for the server's answer and any agent replies."""
        before = len(self.session()["log"])
        action()
        self.wait(lambda d: len(self.session()["log"]) > before)
        return self.settled()

    def click_square(self, square: str) -> None:
        self.css(f'#board [data-square="{square}"]').click()

    def click_button(self, element_id: str) -> None:
        self.wait(lambda d: self.css(f"#{element_id}").is_displayed() and self.css(f"#{element_id}").is_enabled())
        self.css(f"#{element_id}").click()

    def error(self) -> str:
        banner = self.css("#error")
        return banner.text if banner.is_displayed() else ""


@pytest.fixture
def page(browser, site):
    return Page(browser, site)


def test_a_whole_tictactoe_game_against_minimax_by_clicking_cells(page):
    session = page.new_game("tictactoe", "minimax", seed=3)
    clicks = 0
    while session["phase"] != "over":
        assert session["phase"] == "human" and session["turns"], session
        cell = session["turns"][0]["steps"][0][1]  # the first cell still empty
        session = page.answered(lambda cell=cell: page.click_square(cell))
        clicks += 1
    assert 3 <= clicks <= 5
    cells = session["board"]["cells"]
    assert cells.count("X") == clicks  # every click put an X on the board, and nothing else did
    # minimax plays perfectly: the person who played the first empty cell each time never wins
    assert "wins" in session["result"] and "minimax" in session["result"] or session["result"].startswith("draw")
    assert "(you) wins" not in session["result"]
    assert session["result"] in page.css("#status").text
    assert page.error() == ""


def test_a_checkers_multi_jump_clicked_landing_by_landing(page):
    # Black (you) to move, men on 15 and 16; White men on 8, 18, 19, 25. Black must jump: 15x22x29 (over 18,
    # then 25, crowned on 29), 15x24 (over 19) or 16x23 (over 19). White then takes 19x12 (alphabeta), and
    # Black's king has one move, 29-25, which the server plays for the person.
    start = "B:W8,18,19,25:B15,16"
    session = page.new_game("checkers", "alphabeta:depth=2", seed=1, start=start)
    texts = sorted(t["text"] for t in session["turns"])
    assert texts == ["15x22x29", "15x24", "16x23"]
    page.click_square("15")
    page.click_square("22")  # the first landing: the move goes on (no turn ends on 22)
    assert page.session()["board"]["squares"]["18"] == "w"  # nothing sent yet
    page.click_square("29")
    page.wait(lambda d: any("15x22x29" in line for line in page.session()["log"]))
    session = page.settled()
    assert session["log"][0] == "Black (you) plays 15x22x29"
    squares = session["board"]["squares"]
    assert squares["18"] == "" and squares["15"] == ""  # the man jumped over is gone, and so is the jumper
    assert "B" in squares.values()  # crowned: Black's only piece left is a king
    assert page.error() == ""


def test_a_backgammon_turn_with_a_hit_and_a_bear_off(page):
    # X (you) all home; O has a blot on X's 3-point; seed 0 rolls 6-3 for X: 6/3* 6/off is legal.
    #   p6 p5 p4 p3 p2 p1
    #    4  3  3  o  3  2     (X's home board; O's other 14 checkers in O's home)
    session = page.new_game("backgammon", "pubeval", seed=0, start="eN8HAAg7dw8AAA")
    assert session["board"]["dice"] == [6, 3]
    assert "6/3* 6/off" in [t["text"] for t in session["turns"]]
    page.click_square("p6")
    page.click_square("p3")  # the hit: the partial move is drawn, not sent
    page.click_square("p6")
    page.click_square("off0")
    page.wait(lambda d: any("6/3* 6/off" in line for line in page.session()["log"]))
    session = page.settled()
    board = session["board"]
    assert board["off"][0] == 1  # borne off
    assert board["points"][2] >= 0  # O's blot is gone from X's 3-point (X's checker on it, or O entered elsewhere)
    log = "\n".join(session["log"])
    assert "6/3* 6/off" in log
    assert page.error() == ""


def test_a_money_game_with_a_double_and_a_take(page):
    session = page.new_game("backgammon,cube=money", "human", seed=1)
    for _ in range(4):  # opening turns until a side is to roll with the cube in the middle
        if any(c["text"] == "double" for c in session["cube_actions"]):
            break
        turn = page.css("#turn-select")
        assert turn.is_displayed()
        session = page.answered(lambda: page.click_button("btn-play-turn"))  # the first turn, from the keyboard
    assert any(c["text"] == "double" for c in session["cube_actions"])
    doubler = session["to_move"]
    page.click_button("btn-double")
    page.wait(lambda d: any(c["text"] == "take" for c in page.session()["cube_actions"]))
    page.click_button("btn-take")
    page.wait(
        lambda d: page.session()["board"]["cube"]["value"] == 2 and not page.session()["board"]["cube"]["offered"]
    )
    session = page.settled()
    cube = session["board"]["cube"]
    assert cube["owner"] == 1 - doubler  # the taker owns the cube
    assert page.css("#cube").get_attribute("data-value") == "2"
    assert page.error() == ""


def test_a_stored_game_replays_move_by_move_and_its_analysis_opens(page):
    page.open("arena")
    page.wait(lambda d: page.all(".game-row"))
    rows = page.all(".game-row")
    assert len(rows) == 4
    rows_id = rows[0].get_attribute("data-game-id")
    rows[0].click()
    page.wait(lambda d: "#replay/" in d.current_url and page.all("#replay-board svg"))
    replay = "window.selfplayPage.replay"
    game_id = page.d.execute_script(f"return {replay}.id")
    assert str(game_id) == rows_id
    for _ in range(3):
        page.click_button("btn-next")
    assert page.d.execute_script(f"return {replay}.index") == 3
    cells = page.d.execute_script(f"return {replay}.game.positions[{replay}.index].cells")
    assert sum(c != "" for c in cells) == 3  # three moves in: three marks on the board shown
    page.click_button("btn-analyse")
    page.wait(lambda d: page.all("#value-curve"), timeout=60)
    assert page.css("#value-curve").is_displayed()
    moves = page.d.execute_script(f"return {replay}.analysis.moves.length")
    assert moves == len(page.d.execute_script(f"return {replay}.game.moves"))
    page.click_button("btn-first")
    assert page.d.execute_script(f"return {replay}.index") == 0
    assert page.error() == ""


def test_a_bad_agent_spec_is_one_line_in_the_page_and_the_server_goes_on(page):
    page.open("play")
    page.fill("play-game", "tictactoe")
    page.fill("play-opponent", "mcts:c=nan")
    page.css("#btn-new").click()
    page.wait(lambda d: page.error())
    assert "\n" not in page.css("#error-text").text and "Traceback" not in page.css("#error-text").text
    time.sleep(0.1)
    session = page.new_game("tictactoe", "random", seed=0)  # the same server, the next request
    assert session["phase"] == "human"
