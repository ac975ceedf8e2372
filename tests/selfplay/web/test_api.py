"""`selfplay serve`'s HTTP API (docs/web.md) through Starlette's test client: validation, sessions, the arena."""

import math
import socket
import statistics
import threading
import time
import warnings

import pytest

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_game
from selfplay.arena.store import Store
from selfplay.cli import main

starlette = pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")
with warnings.catch_warnings():  # starlette 1.x notes that its TestClient prefers httpx2 to httpx
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from starlette.testclient import TestClient

from selfplay.web import server  # noqa: E402
from selfplay.web.app import create_app  # noqa: E402
from selfplay.web.jobs import JobTable  # noqa: E402
from selfplay.web.session import SessionStateError, WebSession  # noqa: E402

TTT = games.make("tictactoe")


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    """A small arena database: 6 tic-tac-toe games, minimax and random, each colour."""
    path = tmp_path_factory.mktemp("arena") / "arena.sqlite"
    with Store(path) as store:
        for seed in range(6):
            pair = [make_agent("minimax", TTT, seed=seed), make_agent("random", TTT, seed=seed)]
            store.record(play_game(TTT, pair if seed % 2 else pair[::-1], seed=seed))
    return path


@pytest.fixture
def saves(tmp_path):
    folder = tmp_path / "saves"
    folder.mkdir()
    return folder


@pytest.fixture
def client(db, saves):
    return TestClient(create_app(db=db, saves=saves), raise_server_exceptions=False)


def one_line_error(response, status):
    assert response.status_code == status, response.text
    message = response.json()["error"]
    assert message and "\n" not in message and "Traceback" not in message
    return message


def new(client, **body):
    response = client.post("/api/sessions", json=body)
    assert response.status_code == 200, response.text
    return response.json()


def test_meta_lists_games_and_agents(client):
    meta = client.get("/api/meta").json()
    assert {"spec": "backgammon,cube=money", "label": "Backgammon, money play (doubling cube)"} in meta["games"]
    assert meta["agents"]["tictactoe"][0] == {"spec": "minimax", "strength": "perfect play (exhaustive search)"}
    assert meta["db"] == "arena.sqlite"


@pytest.mark.parametrize(
    "body, words",
    [
        ({"game": "chess"}, "unknown game"),
        ({"game": "tictactoe,size=4"}, "tictactoe"),
        ({"game": "tictactoe", "opponent": "nosuchagent"}, "unknown agent"),
        ({"game": "tictactoe", "opponent": "mcts:sims=-1"}, "sims"),
        ({"game": "tictactoe", "opponent": "az:/no/such/file.pt"}, "no checkpoint file"),
        ({"game": "tictactoe", "you": "left"}, "first, second or random"),
        ({"game": "tictactoe", "seed": "x"}, "seed"),
        ({"game": 3}, "game must be a string"),
        ({}, "game is required"),
    ],
)
def test_bad_session_requests_are_400_with_one_line(client, body, words):
    assert words in one_line_error(client.post("/api/sessions", json=body), 400)


def test_bodies_that_are_not_json_objects_are_400(client):
    assert "not JSON" in one_line_error(client.post("/api/sessions", content=b"{nope"), 400)
    assert "JSON object" in one_line_error(client.post("/api/sessions", json=[1]), 400)


def test_unknown_sessions_routes_and_verbs_are_404(client):
    one_line_error(client.get("/api/sessions/nosuch"), 404)
    one_line_error(client.post("/api/sessions/nosuch/move", json={"actions": [4]}), 404)
    one_line_error(client.get("/api/nothing"), 404)
    assert "method not allowed" in one_line_error(client.get("/api/sessions"), 405)
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    sid = new(client, game="tictactoe", opponent="minimax")["id"]
    assert "no action" in one_line_error(client.post(f"/api/sessions/{sid}/fly"), 404)


def test_an_illegal_move_is_400_and_changes_nothing(client):
    data = new(client, game="tictactoe", opponent="minimax", seed=1)
    sid = data["id"]
    for body in ({"actions": [99]}, {"actions": [4, 0]}, {"actions": "b2"}, {"actions": [True]}, {}):
        one_line_error(client.post(f"/api/sessions/{sid}/move", json=body), 400)
    assert client.get(f"/api/sessions/{sid}").json() == data
    assert "no agent is to move" in one_line_error(client.post(f"/api/sessions/{sid}/advance"), 409)
    moved = client.post(f"/api/sessions/{sid}/move", json={"actions": [4]}).json()
    assert moved["phase"] == "agent" and moved["log"] == ["X (you) plays b2"]
    answered = client.post(f"/api/sessions/{sid}/advance").json()
    assert answered["phase"] == "human" and answered["last"]["text"].startswith("O (minimax) plays ")
    assert len(answered["turns"]) == 7 and answered["can_undo"]
    hint = client.post(f"/api/sessions/{sid}/hint").json()
    assert hint["lines"] and hint["best"]["actions"][0] in [t["actions"][0] for t in answered["turns"]]
    undone = client.post(f"/api/sessions/{sid}/undo").json()
    assert undone["board"] == data["board"] and undone["log"][-1] == "taken back"


def test_two_sessions_are_kept_apart(client):
    a = new(client, game="tictactoe", opponent="minimax", seed=1)
    b = new(client, game="tictactoe", opponent="random", you="second", seed=2)
    assert a["id"] != b["id"]
    client.post(f"/api/sessions/{a['id']}/move", json={"actions": [4]})
    assert client.get(f"/api/sessions/{b['id']}").json() == b
    assert client.get(f"/api/sessions/{a['id']}").json()["board"]["cells"][4] == "X"


def test_save_writes_only_into_the_saves_folder(client, saves, tmp_path):
    sid = new(client, game="tictactoe", opponent="minimax", seed=1)["id"]
    client.post(f"/api/sessions/{sid}/move", json={"actions": [4]})
    for name in ("../escape.txt", "a/b.txt", "..", ".hidden", "a\\b", ""):
        one_line_error(client.post(f"/api/sessions/{sid}/save", json={"name": name}), 400)
    one_line_error(client.post(f"/api/sessions/{sid}/save", json={"name": "g.txt", "replace": "yes"}), 400)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert client.post(f"/api/sessions/{sid}/save", json={"name": "g.txt"}).json() == {"saved": "g.txt"}
    assert sorted(p.name for p in tmp_path.iterdir()) == before and [p.name for p in saves.iterdir()] == ["g.txt"]
    assert "b2" in (saves / "g.txt").read_text()
    assert "exists" in one_line_error(client.post(f"/api/sessions/{sid}/save", json={"name": "g.txt"}), 409)
    client.post(f"/api/sessions/{sid}/advance")
    assert client.post(f"/api/sessions/{sid}/save", json={"name": "g.txt", "replace": True}).status_code == 200
    record = client.get(f"/api/sessions/{sid}/record")
    assert (
        record.text == (saves / "g.txt").read_text()
        or record.text.splitlines()[2:] == ((saves / "g.txt").read_text().splitlines()[2:])
    )
    assert 'filename="tictactoe.txt"' in record.headers["content-disposition"]


def test_an_unexpected_error_is_a_500_line_and_the_server_goes_on(client, monkeypatch):
    sid = new(client, game="tictactoe", opponent="minimax")["id"]

    def broken(self):
        raise KeyError("boom")

    monkeypatch.setattr(WebSession, "hint", broken)
    assert one_line_error(client.post(f"/api/sessions/{sid}/hint"), 500) == "internal error: 'boom'"
    assert client.get(f"/api/sessions/{sid}").status_code == 200


def test_the_least_recently_used_session_is_dropped_beyond_the_cap(db, saves):
    client = TestClient(create_app(db=db, saves=saves, max_sessions=2), raise_server_exceptions=False)
    first, second = new(client, game="tictactoe")["id"], new(client, game="tictactoe")["id"]
    client.get(f"/api/sessions/{first}")  # used: the second is now the oldest
    new(client, game="tictactoe")
    assert client.get(f"/api/sessions/{first}").status_code == 200
    one_line_error(client.get(f"/api/sessions/{second}"), 404)


def test_a_watched_game_plays_to_the_end(client):
    data = new(client, game="tictactoe", watch=["minimax", "random"], seed=0)
    assert data["mode"] == "watch" and [s["human"] for s in data["seats"]] == [False, False]
    while data["phase"] != "over":
        data = client.post(f"/api/sessions/{data['id']}/advance").json()
    assert data["result"] and data["log"][-1] == f"game over: {data['result']}"


def test_arena_games_are_paged_and_filtered(client, db):
    with Store(db, readonly=True) as store:
        every = store.games()
    page = client.get("/api/arena/games?per_page=4").json()
    assert page["total"] == 6 and page["page"] == 1 and [g["id"] for g in page["games"]] == [g.id for g in every[:4]]
    page2 = client.get("/api/arena/games?per_page=4&page=2").json()
    assert [g["id"] for g in page2["games"]] == [g.id for g in every[4:]]
    assert page2["games"][0]["plies"] == len(every[4].actions) and page2["games"][0]["agents"] == list(every[4].agents)
    minimax = next(a for a in every[0].agents if a.startswith("minimax"))
    losses = client.get("/api/arena/games", params={"agent": minimax, "result": "loss"}).json()
    assert losses["total"] == 0  # minimax never loses
    x_wins = client.get("/api/arena/games", params={"result": "1-0", "game": "tictactoe"}).json()
    assert x_wins["total"] == sum(g.result == "1-0" for g in every)
    short = client.get("/api/arena/games", params={"max_plies": 7}).json()
    assert short["total"] == sum(len(g.actions) <= 7 for g in every)
    for query in ("page=0", "page=x", "per_page=1000", "result=won", "result=win", "min_plies=-1", "game=chess"):
        one_line_error(client.get(f"/api/arena/games?{query}"), 400)


def test_a_stored_game_replays_every_position(client, db):
    with Store(db, readonly=True) as store:
        stored = store.games()[0]
    data = client.get(f"/api/arena/games/{stored.id}").json()
    assert len(data["positions"]) == len(stored.actions) + 1 and len(data["moves"]) == len(stored.actions)
    assert [m["text"] for m in data["moves"]] == stored.moves and data["names"] == list(stored.agents)
    assert data["kind"] == "tictactoe" and data["moves"][0]["steps"][1] is not None
    one_line_error(client.get("/api/arena/games/9999"), 404)
    one_line_error(client.get("/api/arena/games/abc"), 400)


def test_an_analysis_job_completes_with_progress(client, db):
    with Store(db, readonly=True) as store:
        stored = store.games()[0]
    one_line_error(client.post("/api/arena/games/9999/analysis"), 404)
    one_line_error(client.post(f"/api/arena/games/{stored.id}/analysis", json={"agent": "nosuch"}), 400)
    job = client.post(f"/api/arena/games/{stored.id}/analysis").json()["job"]
    deadline = time.monotonic() + 30
    while (status := client.get(f"/api/jobs/{job}").json())["state"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert status["state"] == "done" and status["error"] is None
    assert status["total"] == status["done"] == len(stored.actions)
    moves = status["analysis"]["moves"]
    assert [m["move"] for m in moves] == stored.moves and [m["step"] for m in moves] == list(range(len(moves)))
    assert all(m["best_steps"] and m["best_steps"][0][1] for m in moves)
    assert client.post(f"/api/arena/games/{stored.id}/analysis").json()["job"] == job  # asked again: the same job
    one_line_error(client.get("/api/jobs/nosuch"), 404)


def test_ratings_and_the_plot(client):
    data = client.get("/api/arena/ratings").json()
    assert data["games"] == ["tictactoe"] and data["game"] == "tictactoe" and data["warning"] is None
    (group,) = data["groups"]
    assert group["anchor"] == "random" and {r["agent"].split(":")[0] for r in group["rows"]} == {"minimax", "random"}
    assert sum(r["games"] for r in group["rows"]) == 12
    one_line_error(client.get("/api/arena/ratings?game=chess"), 400)
    png = client.get("/api/arena/plot.png?game=tictactoe")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"


@pytest.fixture(scope="module")
def pairs_db(tmp_path_factory):
    """Two games' pairs: tic-tac-toe minimax v random and minimax v mcts (draws), backgammon v random (points)."""
    path = tmp_path_factory.mktemp("pairs") / "arena.sqlite"
    bg = games.make("backgammon")
    plan = [(TTT, "minimax", "random")] * 3 + [(TTT, "minimax", "mcts:sims=20")] * 2
    plan += [(bg, "pubeval", "random")] * 2 + [(bg, "mcts:sims=2", "random")] * 3
    with Store(path) as store:
        for seed, (game, x, y) in enumerate(plan):
            pair = [make_agent(x, game, seed=seed), make_agent(y, game, seed=seed)]
            store.record(play_game(game, pair if seed % 2 else pair[::-1], seed=seed))
    return path


def by_hand(stored, a, b):
    """W/D/L and the payoffs of `a` against `b`, counted game by game from the stored results."""
    wdl, mine = [0, 0, 0], []
    for g in stored:
        if set(g.agents) == {a, b}:
            me = g.agents.index(a)
            wdl[0 if g.payoffs[me] > g.payoffs[1 - me] else 2 if g.payoffs[me] < g.payoffs[1 - me] else 1] += 1
            mine.append(g.payoffs[me])
    return wdl, mine


def test_ratings_list_each_pairs_head_to_head(pairs_db, saves):
    client = TestClient(create_app(db=pairs_db, saves=saves), raise_server_exceptions=False)
    with Store(pairs_db, readonly=True) as store:
        every = store.games()
    for game in ("tictactoe", "backgammon"):
        stored = [g for g in every if g.game == game]
        agents = sorted({a for g in stored for a in g.agents})
        pairs = client.get("/api/arena/ratings", params={"game": game}).json()["pairs"]
        expected = [(a, b) for a in agents for b in agents if a < b and by_hand(stored, a, b)[1]]
        assert [(p["a"], p["b"]) for p in pairs] == expected and len(pairs) == 2
        for p in pairs:
            (w, d, lost), mine = by_hand(stored, p["a"], p["b"])
            assert (p["games"], p["w"], p["d"], p["l"]) == (len(mine), w, d, lost)
            assert p["score"] == pytest.approx((w + d / 2) / len(mine), abs=1e-4)
            if game == "tictactoe":  # no points beyond the win: no ppg
                assert p["ppg"] is None and p["ppg_se"] is None
            else:  # unpaired games: the mean payoff and its plain standard error
                assert p["ppg"] == pytest.approx(statistics.mean(mine), abs=1e-4)
                se = statistics.stdev(mine) / math.sqrt(len(mine))
                assert p["ppg_se"] == pytest.approx(se, abs=1e-4)
    ttt = {
        (p["a"].split(":")[0], p["b"].split(":")[0]): p
        for p in client.get("/api/arena/ratings?game=tictactoe").json()["pairs"]
    }
    assert ttt[("minimax", "random")]["l"] == 0 and ttt[("mcts", "minimax")]["d"] >= 1  # minimax never loses
    bg = client.get("/api/arena/ratings?game=backgammon").json()["pairs"]
    assert any(abs(payoff) > 1 for g in every if g.game == "backgammon" for payoff in g.payoffs)  # points counted
    assert all(p["games"] for p in bg)


def test_without_a_database_the_arena_is_404(saves):
    client = TestClient(create_app(db=None, saves=saves), raise_server_exceptions=False)
    assert "--db" in one_line_error(client.get("/api/arena/ratings"), 404)
    one_line_error(client.get("/api/arena/games"), 404)
    assert client.get("/api/meta").json()["db"] is None


def test_serve_refuses_a_bad_database_a_taken_port_and_a_missing_extra(tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("not a database")
    assert main(["serve", "--db", str(bad), "--saves", str(tmp_path)]) == 2
    assert "is not a readable arena database" in capsys.readouterr().err
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["serve", "--saves", str(tmp_path), "--port", str(port)]) == 2
    assert f"port {port} on 127.0.0.1 is in use" in capsys.readouterr().err
    monkeypatch.setattr(
        server, "web_extra_missing", lambda: "selfplay serve needs the web extra: pip install 'selfplay[web]'"
    )
    assert main(["serve", "--saves", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "selfplay serve: error: selfplay serve needs the web extra: pip install 'selfplay[web]'"
    assert server.is_loopback("127.0.0.1") and server.is_loopback("::1") and not server.is_loopback("0.0.0.0")


def test_a_failed_job_says_why_in_one_line_and_running_jobs_are_capped():
    table = JobTable(running=1)
    gate = threading.Event()

    def slow(progress, total):
        total(2)
        progress(1)
        gate.wait(10)
        return {"ok": True}

    def broken(progress, total):
        raise ValueError("no such agent\nsecond line")

    job = table.start("slow", slow)
    with pytest.raises(SessionStateError, match="1 analyses are running"):
        table.start("other", broken)
    assert table.start("slow", slow) is job  # the same key: the same job
    gate.set()
    deadline = time.monotonic() + 10
    while job.to_json()["state"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert job.to_json() == {
        "id": job.id,
        "state": "done",
        "done": 2,
        "total": 2,
        "analysis": {"ok": True},
        "error": None,
    }
    failed = table.start("other", broken)
    while failed.to_json()["state"] == "running":
        time.sleep(0.01)
    assert failed.to_json()["error"] == "no such agent" and failed.to_json()["state"] == "failed"
