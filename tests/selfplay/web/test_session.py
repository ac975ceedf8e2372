"""The browser's game (`selfplay.web.session.WebSession`): the terminal session's rules, one request at a time."""

import random

import pytest

import games
from games.backgammon.state import START_POSITION_ID
from games.base import sample_outcome
from games.spec import make_game
from selfplay.web.session import SessionInputError, SessionStateError, WebSession, check_save_name, turn_listing


def turn(session, text):
    """The actions of the listed turn written `text`."""
    return next(t["actions"] for t in session.to_json()["turns"] if t["text"] == text)


def until_human(session):
    """Let the agents play until a person is to move (or the game is over)."""
    while session.phase == "agent":
        session.advance()


def test_a_whole_tictactoe_game_against_minimax_is_never_won():
    for seed in range(3):
        s = WebSession.create("t", "tictactoe", "minimax", "first" if seed % 2 == 0 else "second", seed)
        while s.phase != "over":
            if s.phase == "agent":
                s.advance()
            else:
                data = s.to_json()
                assert data["turns"] and all(len(t["actions"]) == 1 for t in data["turns"])
                s.move(data["turns"][seed % len(data["turns"])]["actions"])
        data = s.to_json()
        assert "(you) wins" not in data["result"]
        assert data["result"] == "draw" or data["result"].startswith(
            "O (minimax) wins" if seed % 2 == 0 else "X (minimax)"
        )
        assert data["log"][-1] == f"game over: {data['result']}" and data["phase"] == "over" and data["turns"] == []
        assert data["board"]["kind"] == "tictactoe" and data["can_undo"]


def test_a_refused_move_changes_nothing_and_says_why():
    s = WebSession.create("t", "tictactoe", "minimax", "first", 0)
    before = s.to_json()
    with pytest.raises(SessionInputError, match="not a legal whole turn"):
        s.move([4, 0])
    with pytest.raises(SessionInputError, match="actions"):
        s.move("b2")
    with pytest.raises(SessionStateError, match="no agent is to move"):
        s.advance()
    assert s.to_json() == before


def test_undo_keeps_the_dice_in_backgammon():
    s = WebSession.create("t", "backgammon", "pubeval", "first", 4)
    until_human(s)
    first = s.to_json()
    s.move(first["turns"][0]["actions"])
    until_human(s)
    second = s.to_json()
    s.undo()
    again = s.to_json()
    assert again["board"] == first["board"] and again["log"][-1] == "taken back"
    s.move(first["turns"][0]["actions"])  # the same play: the same rolls after it, for both sides
    until_human(s)
    assert s.to_json()["board"] == second["board"]


def test_a_forced_turn_is_played_for_the_human_and_undo_goes_back_past_it():
    # Black (you) plays 17-21; White captures 13x6; Black's only move is then 21-25, played for you
    start = "B:W13,16,26:B9,17"
    s = WebSession.create("t", "checkers", "alphabeta:depth=1", "first", 0, start=start)
    s.move(turn(s, "17-21"))
    s.advance()
    log = s.to_json()["log"]
    assert "Black (you): only one legal move, played for you: 21-25" in log
    until_human(s)
    s.undo()
    assert s.play.steps == [] and s.state.to_fen() == start


def test_resign_states_the_points_in_money_play():
    game = make_game("backgammon,cube=money")
    start = game.from_position_id(START_POSITION_ID, player=0, cube_value=16, cube_owner=0)
    s = WebSession.create("t", "backgammon,cube=money", "pubeval", "first", 1, start=start.gnubg_id())
    data = s.to_json()
    assert {a["text"] for a in data["cube_actions"]} == {"roll", "double"}
    assert [(o["kind"], o["points"]) for o in data["resign_options"]] == [
        ("single", 16),
        ("gammon", 32),
        ("backgammon", 48),
    ]
    assert data["resign_options"][1]["text"] == "X (you) resigns a gammon; O (pubeval) wins 32 points"
    with pytest.raises(SessionInputError, match="give one of single, gammon, backgammon"):
        s.resign("all")
    s.resign("gammon")
    data = s.to_json()
    assert data["phase"] == "over" and data["result"] == "X (you) resigns a gammon; O (pubeval) wins 32 points"
    assert not data["can_undo"] and data["resign_options"] == []
    assert "32" in s.record_text()
    with pytest.raises(SessionStateError):
        s.move([0])


def test_a_resigned_game_of_a_match_scores_and_the_next_game_begins():
    s = WebSession.create("t", "backgammon,match=3", "pubeval", "first", 2)
    until_human(s)
    assert [o["kind"] for o in s.to_json()["resign_options"]] == ["single", "gammon", "backgammon", "match"]
    s.resign("single")
    until_human(s)
    data = s.to_json()
    assert data["result"] is None and data["board"]["match"]["score"] == [0, 1] and not data["can_undo"]
    assert (
        "X (you) resigns a single game; O (pubeval) wins 1 point; match to 3: X (you) 0, O (pubeval) 1; game 2 begins"
        in data["log"]
    )
    s.resign("match")
    assert s.result == "X (you) resigns the match; O (pubeval) wins"
    assert s.record_text().count("; result: ") >= 1


def test_tictactoe_resigns_the_game():
    s = WebSession.create("t", "tictactoe", "minimax", "first", 0)
    assert s.to_json()["resign_options"] == [
        {"kind": "single", "points": None, "text": "X (you) resigns; O (minimax) wins"}
    ]
    s.resign()
    assert s.result == "X (you) resigns; O (minimax) wins"
    assert "# Result: X (you) resigns; O (minimax) wins" in s.record_text()


def test_a_double_and_a_take_in_money_play():
    s = WebSession.create("t", "backgammon,cube=money", "human", "first", 2)
    while not s.to_json()["cube_actions"]:  # the opening roll is played; the next player may double
        s.move(s.to_json()["turns"][0]["actions"])
    data = s.to_json()
    doubler = data["to_move"]
    double = next(a["action"] for a in data["cube_actions"] if a["text"] == "double")
    s.move([double])
    data = s.to_json()
    assert data["to_move"] == 1 - doubler and {a["text"] for a in data["cube_actions"]} >= {"take", "drop"}
    assert data["board"]["cube"]["offered"]
    s.move([next(a["action"] for a in data["cube_actions"] if a["text"] == "take")])
    data = s.to_json()
    assert data["board"]["cube"]["value"] == 2 and data["board"]["cube"]["owner"] == 1 - doubler
    assert data["log"][-3].endswith(": double") and data["log"][-2].endswith(": take")
    assert data["log"][-1].startswith("roll: ") and data["to_move"] == doubler and data["turns"]


def test_the_agent_takes_a_double():
    s = WebSession.create("t", "backgammon,cube=money", "pubeval", "first", 5)
    until_human(s)
    while not s.to_json()["cube_actions"]:
        s.move(s.to_json()["turns"][0]["actions"])
        until_human(s)
    s.move([next(a["action"] for a in s.to_json()["cube_actions"] if a["text"] == "double")])
    assert s.phase == "agent"
    s.advance()
    data = s.to_json()
    assert "O (pubeval): take" in data["log"] and data["last"]["text"] == "O (pubeval): take"
    assert data["board"]["cube"]["value"] == 2


def test_watch_two_agents():
    s = WebSession.create("t", "tictactoe", watch=["minimax", "random"], seed=3)
    assert s.mode == "watch" and s.phase == "agent" and not s.can_undo
    while s.phase != "over":
        s.advance()
    assert s.result is not None and s.result.startswith(("X (minimax) wins", "draw"))


def test_bad_choices_are_one_line_errors():
    for kwargs, words in [
        ({"game": "chess"}, "unknown game"),
        ({"game": "tictactoe", "opponent": "pubeval"}, "pubeval"),
        ({"game": "tictactoe", "you": "middle"}, "first, second or random"),
        ({"game": "tictactoe", "watch": ["minimax"]}, "two agent specs"),
        ({"game": "tictactoe", "watch": ["minimax", "random"], "opponent": "random"}, "give no opponent"),
        ({"game": "checkers", "start": "nonsense"}, "bad FEN"),
    ]:
        with pytest.raises(SessionInputError, match=words) as e:
            WebSession.create("t", **kwargs)
        assert "\n" not in str(e.value)


@pytest.mark.parametrize("name", ["a/b.txt", "..", "../x", ".hidden", "a\\b", "", " x"])
def test_save_names_are_plain_file_names(name):
    with pytest.raises(SessionInputError):
        check_save_name(name)


def test_the_turn_listing_is_games_turns_with_one_line_per_distinct_play():
    game = make_game("backgammon")
    rng = random.Random(3)
    state, checked = game.initial_state(), 0
    while not state.is_terminal() and checked < 12:
        if state.is_chance():
            state = state.apply(sample_outcome(state, rng))
            continue
        plays, listed, orders, _ = turn_listing(game, state)
        every = games.turns(state)
        assert orders == len(every)
        assert [t.actions for t in plays] == [t.actions for t in games.turns(state, distinct=True)]
        assert [tuple(t["actions"]) for t in listed] == [t.actions for t in plays]
        assert all(len(t["steps"]) == len(t["actions"]) for t in listed)
        state = rng.choice(every).afterstate
        checked += 1
