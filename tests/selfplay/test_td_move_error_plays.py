"""`selfplay bench move-error`'s plays cache (selfplay/bench/move_error.py): an agent's plays are chosen once per
position, then reused."""

from __future__ import annotations

import json

import pytest

import games
from games.backgammon import START_POSITION_ID
from selfplay.bench import move_error
from selfplay.cli import main

G = games.make("backgammon")


class CountingAgent:
    """Plays each position's last distinct play and counts its decisions."""

    def __init__(self):
        self.calls = 0

    def choose_turn(self, state):
        self.calls += 1
        return state.plays()[-1].actions


def test_an_agents_plays_are_chosen_once_and_read_back_from_the_cache(tmp_path):
    states = [G.from_position_id(START_POSITION_ID, dice=d) for d in ((3, 1), (6, 5), (4, 4))]
    agent, known = CountingAgent(), {}
    picks, _ = move_error.agent_plays(agent, states, known)
    assert picks == [len(s.plays()) - 1 for s in states] and agent.calls == 3
    cache = tmp_path / "plays.json"
    cache.write_text(json.dumps({"agent#1": known}))
    again, _ = move_error.agent_plays(agent, states, move_error.load_plays(cache)["agent#1"])
    assert again == picks and agent.calls == 3  # nothing chosen again


def test_a_file_that_is_not_a_plays_cache_is_refused_by_name(tmp_path):
    bad = tmp_path / "judged.json"
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="judged.json: not a plays cache"):
        move_error.load_plays(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="judged.json: not a plays cache"):
        move_error.load_plays(bad)
    assert move_error.load_plays(tmp_path / "absent.json") == {}


def test_the_benchmark_is_a_selfplay_bench_entry_and_refuses_a_missing_database(tmp_path, capsys):
    assert main(["bench", "move-error", "--db", str(tmp_path / "none.sqlite"), "--agents", "pubeval"]) == 2
    assert "none.sqlite: no such file" in capsys.readouterr().err
