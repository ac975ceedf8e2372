"""`selfplay bench web`: move latency over HTTP and the arena's paged requests, at a tiny size."""

import json

import pytest

from selfplay.arena.store import Store
from selfplay.bench import web
from selfplay.cli import main

pytest.importorskip("starlette", reason="the web extra (selfplay[web]) is not installed")
pytest.importorskip("uvicorn", reason="the web extra (selfplay[web]) is not installed")


def test_the_store_holds_valid_distinct_records_and_is_built_once(tmp_path):
    db = tmp_path / "web.sqlite"
    web.build_store(db, 300, seed=0, progress=False)
    with Store(db, readonly=True) as store:
        stored = store.games()
        total, page = store.page(agent="minimax", offset=0, limit=10)
    assert len(stored) == 300 and len({g.game_key for g in stored}) == 300
    assert all(g.result in ("1-0", "0-1", "1/2-1/2") and 5 <= len(g.actions) <= 9 for g in stored)
    assert 0 < total < 300 and all("minimax" in g.agents for g in page)
    assert not (tmp_path / "web.sqlite.partial").exists()


def test_the_benchmark_times_moves_and_pages_and_prints_json(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(web, "MANY_ORDERS", web.MANY_ORDERS[:1])  # the extreme position is slow: one is enough
    db = tmp_path / "web.sqlite"
    args = ["bench", "web", "--moves", "3", "--big-repeats", "1", "--games", "120", "--db", str(db), "--repeats", "2"]
    assert main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stored"] == 120 and db.is_file()
    names = [m["name"] for m in out["moves"]]
    assert names[:4] == [f"{g}: move" for g in web.MOVE_GAMES]
    assert all(m["n"] == 3 and 0 < m["median_ms"] <= m["p95_ms"] <= m["max_ms"] for m in out["moves"][:4])
    assert "9,470 orders" in out["moves"][4]["note"]
    paging = {p["name"]: p for p in out["paging"]}
    assert paging["games: last page (3)"]["note"] == "120 match"
    assert paging["ratings: first (fit)"]["note"] == "120 games rated"
    assert out["memory"]["peak_rss_after_paging_mib"] >= out["memory"]["peak_rss_before_mib"] > 0
    assert main([*args[:-2], "--only", "paging", "--repeats", "1"]) == 0  # the store is kept, not built again
    text = capsys.readouterr().out
    assert "arena browser, 120 stored games (ms):" in text and "move latency" not in text


def test_bad_flags_are_one_line_errors(tmp_path, capsys):
    assert main(["bench", "web", "--moves", "0"]) == 2
    assert "--moves must be >= 1, got 0" in capsys.readouterr().err
    assert main(["bench", "web", "--db", str(tmp_path)]) == 2
    assert "is a folder; give a file" in capsys.readouterr().err
