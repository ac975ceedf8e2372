"""Legal decisions against an independent engine: OpenSpiel's checkers, recorded along random games.

The fixture (tests/games/checkers/data/openspiel_checkers_games.json) was written by
tools/openspiel_checkers_trace.py; it holds, for every step of six random OpenSpiel games
chosen for the number of positions with kings, the set of legal (from, to) decisions and the one
played. Our engine must offer exactly the same decisions at every step, multi-jump continuations
included, and end each game with the same winner.
"""

import json
from pathlib import Path

import pytest

from games.checkers import Checkers

FIXTURE = json.loads((Path(__file__).parent / "data" / "openspiel_checkers_games.json").read_text())
GAME = Checkers()


@pytest.mark.parametrize("record", FIXTURE["games"], ids=lambda g: f"seed{g['seed']}")
def test_same_legal_decisions_as_openspiel(record):
    state = GAME.initial_state()
    kings_seen = 0
    for i, step in enumerate(record["steps"]):
        legal_text, played_text = step.split(" | ")
        theirs = sorted(tuple(int(x) for x in m.split("-")) for m in legal_text.split())
        ours = sorted(state.action_squares(a)[:2] for a in state.legal_actions())
        assert ours == theirs, f"step {i} at {state.to_fen()} (jumping: {state.jumper >= 0})"
        kings_seen += state.kings != 0
        played = tuple(int(x) for x in played_text.split("-"))
        (action,) = [a for a in state.legal_actions() if state.action_squares(a)[:2] == played]
        state = state.apply(action)
    assert state.is_terminal() and state.end_reason == "no move"
    assert state.returns() == tuple(record["returns"])
    assert kings_seen > 50
