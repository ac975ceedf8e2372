"""benchmarks/td_move_error.py's plays cache: an agent's plays are chosen once per position, then reused."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

import games
from games.backgammon import START_POSITION_ID

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "td_move_error.py"
_spec = importlib.util.spec_from_file_location("td_move_error", _PATH)
td_move_error = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(td_move_error)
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
    picks, _ = td_move_error.agent_plays(agent, states, known)
    assert picks == [len(s.plays()) - 1 for s in states] and agent.calls == 3
    cache = tmp_path / "plays.json"
    cache.write_text(json.dumps({"agent#1": known}))
    again, _ = td_move_error.agent_plays(agent, states, td_move_error.load_plays(cache)["agent#1"])
    assert again == picks and agent.calls == 3  # nothing chosen again


def test_a_file_that_is_not_a_plays_cache_is_refused_by_name(tmp_path):
    bad = tmp_path / "judged.json"
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="judged.json: not a plays cache"):
        td_move_error.load_plays(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="judged.json: not a plays cache"):
        td_move_error.load_plays(bad)
    assert td_move_error.load_plays(tmp_path / "absent.json") == {}
