"""gnubg Match IDs: the bit layout, and round trips against GNU Backgammon 1.07 itself, field by field.

The gnubg tests drive gnubg's embedded Python (tests/games/backgammon/data/gnubg_match_ids.py): it either sets our
combined 'POSITIONID:MATCHID' (ours -> gnubg) or builds a position by gnubg's own commands (new
match, set score, set crawford, set turn, set board, set cube, set dice, double, move, drop) and
reports gnubg's ID and its reading of every field (gnubg -> ours).
"""

import json
import os
import random
import subprocess
import tempfile
from pathlib import Path

import pytest

import games
from games import NotationError
from games.backgammon import DOUBLE, DROP, ROLL, action_id
from games.backgammon.cube import (
    GAME_DROP,
    GAME_NONE,
    GAME_OVER,
    GAME_PLAYING,
    MatchIdFields,
    decode_match_id,
    encode_match_id,
)
from games.base import sample_outcome
from selfplay.baselines.gnubg import find_gnubg
from tests.gnubg_testing import needs_gnubg

SCRIPT = Path(__file__).parent / "data" / "gnubg_match_ids.py"
MONEY = games.make("backgammon", cube="money")


def fields(**changes) -> MatchIdFields:
    base = MatchIdFields(1, None, 0, False, GAME_PLAYING, 0, False, 0, (0, 0), 0, (0, 0), True)
    return base._replace(**changes)


# -- the bit layout, on IDs gnubg 1.07 wrote (recorded from its own sessions) ---------------------

# gnubg: new match 7; set score 2 3; set turn 0 (player 0 on roll, no dice); double
GNUBG_DOUBLED = "MBngACAAGAAE"
# gnubg: ... then drop (player 0 wins 1 point: score 3-3, game state 4 = dropped, player 1's turn)
GNUBG_DROPPED = "MAzgADAAGAAE"
# gnubg: new match 7; set score 2 1; set turn 1; cube 2 owned by 0; dice 2-1; player 1 bears off (gammon)
GNUBG_OVER = "AQLgACAAKAAE"
# gnubg: set jacoby off; new session (player 1 won the opening with 2-1)
GNUBG_NO_JACOBY = "cAkFAAAAAAAE"


def test_match_ids_written_by_gnubg_decode_field_by_field():
    assert decode_match_id(GNUBG_DOUBLED) == fields(
        turn=1, double_offered=True, match_length=7, score=(2, 3), jacoby=False
    )
    assert decode_match_id(GNUBG_DROPPED) == fields(
        game_state=GAME_DROP, turn=1, match_length=7, score=(3, 3), jacoby=False
    )
    assert decode_match_id(GNUBG_OVER) == fields(
        cube_value=2, cube_owner=0, game_state=GAME_OVER, match_length=7, score=(2, 5), jacoby=False
    )
    assert decode_match_id(GNUBG_NO_JACOBY) == fields(player_on_roll=1, turn=1, dice=(2, 1), jacoby=False)
    for mid in (GNUBG_DOUBLED, GNUBG_DROPPED, GNUBG_OVER, GNUBG_NO_JACOBY):
        assert encode_match_id(decode_match_id(mid)) == mid


def test_our_states_write_the_match_ids_gnubg_wrote_for_them():
    g7 = games.make("backgammon", match=7)
    # The drop: player 0 on roll at 2-3 doubles, player 1 drops.
    on_roll = g7.from_points({6: 5, 8: 3, 13: 5, 24: 2}, {6: 5, 8: 3, 13: 5, 24: 2}, player=0, score=(2, 3))
    assert on_roll.apply(DOUBLE).match_id() == GNUBG_DOUBLED
    dropped = on_roll.apply(DOUBLE).apply(DROP)
    assert dropped.score == (3, 3) and dropped.game_result.points == 1  # the match goes on: the next opening
    # The gammon: player 1 bears off its last checker with the cube at 2 (owned by 0), 2-1 -> 2-5.
    last = g7.from_points({1: 1}, {18: 2, 13: 13}, dice=(2, 1), player=1, cube_value=2, cube_owner=0, score=(2, 1))
    assert last.apply(action_id(1, 2)).score == (2, 5)
    # A 3-point match would end there; in 7 the next game starts: check the terminal form in a 3-point match.
    g3 = games.make("backgammon", match=3)
    end = g3.from_points({1: 1}, {18: 2, 13: 13}, dice=(2, 1), player=1, cube_value=2, cube_owner=0, score=(2, 1))
    over = end.apply(action_id(1, 2))
    assert over.is_terminal() and over.match_id() == "AQJgACAAKAAE"  # gnubg's ID at the end of that match
    no_jacoby = games.make("backgammon", cube="money", jacoby=False).initial_state()
    opened = no_jacoby.apply(no_jacoby.game.roll_outcome(1, 2, opening=True))
    assert opened.match_id() == GNUBG_NO_JACOBY


@pytest.mark.parametrize(
    "text, words",
    [
        ("4HPwATDgc/ABMA:cAkAAAAAAAA", "12 base64 characters"),
        ("4HPwATDgc/ABMA:cAkAAAAAAAA!", "12 base64 characters"),
        ("4HPwATDgc/ABMA:cAngACAAKAAE", "is for a 7-point match; this game is money play"),
        ("4HPwATDgc/ABMA:cAkFAAAAAAAE", "without the Jacoby rule; this game has jacoby=True"),
        ("AAAAAOD/gwEAAA:" + encode_match_id(fields(game_state=GAME_OVER)), "finished game"),
        ("4HPwATDgc/ABMA:cIkWAAAAAAA/", "stray bits"),
        ("APD/wQABAAAAAA:QRkAAAAAAAAA", "a beaver awaits the doubler's answer"),  # gnubg: double; beaver
    ],
)
def test_bad_combined_ids_are_one_line_notation_errors(text, words):
    with pytest.raises(NotationError, match=words) as e:
        MONEY.parse_position(text)
    assert "\n" not in str(e.value)


def test_the_opening_of_a_match_game_is_gnubgs_no_game_state_with_the_score():
    g = games.make("backgammon", match=5)
    s = g.opening(score=(4, 2), crawford=True)
    f = s.match_id_fields()
    assert (f.game_state, f.score, f.crawford, f.match_length, f.dice) == (GAME_NONE, (4, 2), True, 5, (0, 0))
    back = g.parse_position(s.gnubg_id())
    assert back.key() == s.key() and back.turn == -1 and back.crawford


def test_a_match_id_mid_play_is_refused():
    s = MONEY.from_points({6: 2, 5: 2}, {6: 2}, dice=(3, 1), player=0)
    half = s.apply(s.legal_actions()[0])
    with pytest.raises(ValueError, match="mid-play"):
        half.match_id()
    assert "Match ID" not in half.render() and "Match ID" in s.render()


# -- against gnubg itself ----------------------------------------------------------------------------


def run_gnubg(jobs: list[list[str]]) -> list[dict]:
    """gnubg's answers to the jobs (lists of commands), one gnubg process for all."""
    with tempfile.TemporaryDirectory() as tmp:
        jobs_path, answers_path = Path(tmp, "jobs.json"), Path(tmp, "answers.json")
        jobs_path.write_text(json.dumps(jobs))
        env = {**os.environ, "SELFPLAY_JOBS": str(jobs_path), "SELFPLAY_ANSWERS": str(answers_path)}
        done = subprocess.run(
            [find_gnubg(), "-t", "-q", "-r", "-p", str(SCRIPT)],
            env=env,
            cwd=tmp,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=300,
        )
        answers = [json.loads(line) for line in answers_path.read_text().splitlines()]
    assert done.returncode == 0 and len(answers) == len(jobs), (
        f"gnubg exited with {done.returncode} at job {len(answers)}: {jobs[len(answers) :][:1]}"
    )
    return answers


NO_CUBEINFO = "#no cubeinfo"  # gnubg 1.07's cubeinfo() segfaults on a match cube of 256 or more


def gnubg_job(state) -> list[str]:
    """The gnubg commands that set our state, and ask its reading of every field gnubg can give."""
    job = ["set gnubgid " + state.gnubg_id()]
    return job + [NO_CUBEINFO] if state.match_length and state.cube_value >= 256 else job


def assert_fields_agree(state, answer: dict, where: str) -> None:
    """Our state's facts equal gnubg's reading of the same position, field by field."""
    f = state.match_id_fields()
    if answer.get("error") == "LookupError: cubeinfo not asked":  # the fields posinfo() gives, and the ID
        got = (answer["dice"], answer["turn"], bool(answer["doubled"]), answer["gamestate"])
        assert got == (sorted(f.dice, reverse=True), f.turn, f.double_offered, f.game_state), where
        assert decode_match_id(answer["id"].split(":")[1]) == f, where
        return
    assert "error" not in answer, f"{where}: gnubg: {answer['error']}"
    theirs = {
        "cube": answer["cube"],
        "owner": None if answer["owner"] == -1 else answer["owner"],
        "on roll": answer["move"],
        "crawford": bool(answer["crawford"]),
        "game state": answer["gamestate"],
        "turn": answer["turn"],
        "doubled": bool(answer["doubled"]),
        "dice": tuple(sorted(answer["dice"], reverse=True)),
        "match length": answer["matchto"],
        "score": tuple(answer["score"]),
    }
    ours = {
        "cube": state.cube_value,
        "owner": state.cube_owner,
        "on roll": f.player_on_roll,
        "crawford": state.crawford,
        "game state": f.game_state,
        "turn": f.turn,
        "doubled": state.double_offered,
        "dice": f.dice,
        "match length": state.match_length,
        "score": state.score,
    }
    assert ours == theirs, f"{where}: ours {ours} gnubg {theirs}"
    if state.match_length == 0:
        assert bool(answer["jacoby"]) == state.game.jacoby, where


GAMES = [
    games.make("backgammon", cube="money"),
    games.make("backgammon", cube="money", jacoby=False),
    *(games.make("backgammon", match=n) for n in (1, 3, 5, 7, 11, 25)),
]


def random_cube_states(n: int, seed: int) -> list:
    """`n` states met in random money sessions and matches started at random scores (and Crawford games)."""
    rng = random.Random(seed)
    out: list = []
    while len(out) < n:
        game = rng.choice(GAMES)
        state = game.initial_state()
        if game.match_length > 1:
            a, b = rng.randrange(game.match_length), rng.randrange(game.match_length)
            state = game.opening((a, b), crawford=(a == game.match_length - 1) != (b == game.match_length - 1))
        while not state.is_terminal() and len(out) < n:
            d = state.dice
            fresh = state.cube_decision is not None or state.is_chance()
            fresh = fresh or len(d) == 4 or (len(d) == 2 and d[0] != d[1])  # a roll not yet touched
            if fresh and rng.random() < (0.3 if state.cube_decision == "take" else 0.04):
                out.append(state)
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
            else:
                legal = state.legal_actions()
                # double a tenth of the time, so that the cube and the score both move
                if state.cube_decision == "double":
                    state = state.apply(DOUBLE if rng.random() < 0.15 else ROLL)
                else:
                    state = state.apply(rng.choice(legal))
        if state.is_terminal() and len(out) < n:
            out.append(state)
    return out


@needs_gnubg
def test_our_match_ids_round_trip_through_gnubg_field_by_field():
    states = random_cube_states(400, seed=7)
    assert {s.cube_decision for s in states} == {None, "double", "take"}
    assert len({s.score for s in states}) > 40 and any(s.crawford for s in states)
    assert {1, 2, 4, 8, 16} <= {s.cube_value for s in states}
    assert {s.game.match_length for s in states} == {g.match_length for g in GAMES}
    assert any(s.turn < 0 for s in states) and any(s.game.jacoby for s in states)
    jobs = [gnubg_job(s) for s in states]
    for state, answer in zip(states, run_gnubg(jobs), strict=True):
        where = f"{state.gnubg_id()} ({state.game!r})"
        if state.double_offered:
            # gnubg: "SetMatchID cannot handle positions where a double has been offered": it steps
            # back to the offer, which is our state before the DOUBLE
            offer = state.game.from_position_id(
                state.position_id(),
                player=state.turn,
                cube_value=state.cube_value,
                cube_owner=state.cube_owner,
                score=state.score,
                crawford=state.crawford,
            )
            assert offer.cube_decision == "double" and offer.apply(DOUBLE).key() == state.key(), where
            assert answer["id"] == offer.gnubg_id(), where
            assert_fields_agree(offer, answer, where)
            continue
        if state.turn < 0:
            assert "error" in answer, f"{where}: gnubg holds no position before a game's opening roll"
            continue
        if state.is_terminal():
            # gnubg holds no position once a match is over, and its `set gnubgid` puts a finished money
            # game back in play: the finished-games test compares these with games gnubg finishes itself
            continue
        assert answer.get("id") == state.gnubg_id(), f"{where}: gnubg re-wrote it as {answer}"
        assert_fields_agree(state, answer, where)
        if not state.is_terminal():
            back = state.game.parse_position(answer["id"])
            if state.is_chance() and state.may_double(state.turn):
                # the roll after a ROLL decision has the decision's Match ID: it reads back as the decision
                assert back.cube_decision == "double" and back.apply(ROLL).key() == state.key(), where
            else:
                assert back.key() == state.key(), where


def gnubg_built_jobs(n: int, seed: int) -> list[tuple[object, list[str]]]:
    """(game, gnubg commands) building random positions in gnubg: match or money, score, Crawford, cube, roll."""
    rng = random.Random(seed)
    pids = [s.position_id() for s in random_cube_states(60, seed + 1) if not s.is_terminal() and s.turn >= 0]
    out = []
    for _ in range(n):
        game = rng.choice(GAMES)
        n_pts = game.match_length
        commands = [f"set jacoby {'on' if game.jacoby else 'off'}"] if not n_pts else []
        commands.append(f"new match {n_pts}" if n_pts else "new session")
        crawford = False
        if n_pts > 1:
            a, b = rng.randrange(n_pts), rng.randrange(n_pts)
            commands.append(f"set score {a} {b}")
            if ((a == n_pts - 1) != (b == n_pts - 1)) and rng.random() < 0.5:
                commands.append("set crawford on")
                crawford = True
        player = rng.randrange(2)
        commands += [f"set turn {player}", f"set board {rng.choice(pids)}"]
        if not crawford:
            value = 1 << rng.randrange(7)
            if value > 1:
                commands += [f"set cube value {value}", f"set cube owner {rng.randrange(2)}"]
        kind = rng.random()
        if kind < 0.5:
            d1, d2 = rng.randint(1, 6), rng.randint(1, 6)
            commands.append(f"set dice {d1} {d2}")
        elif kind < 0.75:
            commands.append("double")
        out.append((game, commands))
    return out


@needs_gnubg
def test_gnubgs_match_ids_read_as_the_state_gnubg_describes_field_by_field():
    jobs = gnubg_built_jobs(300, seed=11)
    answers = run_gnubg([commands for _, commands in jobs])
    kinds = set()
    for (game, commands), answer in zip(jobs, answers, strict=True):
        where = f"{'; '.join(commands)} -> {answer.get('id')}"
        assert "error" not in answer, where
        state = game.parse_position(answer["id"])
        assert_fields_agree(state, answer, where)
        assert state.gnubg_id() == answer["id"], where
        kinds.add(state.cube_decision or ("dice" if state.dice else "chance"))
    assert kinds == {"double", "take", "dice", "chance"}


@needs_gnubg
def test_finished_games_write_the_match_ids_gnubg_writes():
    # gnubg plays the same endings: a bear-off (gammon with the cube at 2) and a drop, money and match.
    rng = random.Random(3)
    jobs, ours = [], []
    for _ in range(40):
        game = rng.choice(GAMES)
        n_pts = game.match_length
        score = (rng.randrange(max(n_pts, 1)), rng.randrange(max(n_pts, 1))) if n_pts else (0, 0)
        player = rng.randrange(2)
        setup = [f"set jacoby {'on' if game.jacoby else 'off'}"] if not n_pts else []
        setup.append(f"new match {n_pts}" if n_pts else "new session")
        if n_pts > 1:
            setup.append(f"set score {score[0]} {score[1]}")
        cube = 2 if rng.random() < 0.5 else 1
        owner = player if cube > 1 else None
        state = game.from_points({1: 1}, {18: 2, 13: 13}, player=player, score=score, cube_value=cube, cube_owner=owner)
        setup += [f"set turn {player}", f"set board {state.position_id()}"]
        if cube > 1:
            setup += [f"set cube value {cube}", f"set cube owner {player}"]
        jobs.append(setup + ["set dice 2 1", "move 1/off"])
        rolling = state.apply(ROLL) if state.cube_decision == "double" else state
        ours.append(rolling.apply(game.roll_outcome(2, 1)).apply(action_id(1, 2)))
        if state.cube_decision == "double":
            jobs.append(setup + ["double", "drop"])
            ours.append(state.apply(DOUBLE).apply(DROP))
    answers = run_gnubg(jobs)
    compared = {"bear off": 0, "drop": 0}
    for commands, state, answer in zip(jobs, ours, answers, strict=True):
        where = "; ".join(commands)
        assert "id" in answer, f"{where}: {answer}"
        gnubg_fields = decode_match_id(answer["id"].split(":")[1])
        if gnubg_fields.game_state == GAME_PLAYING and "double" in commands:
            continue  # gnubg refuses to double a dead cube (match play); our engine leaves that to agents
        compared["drop" if "drop" in commands else "bear off"] += 1
        if state.is_terminal():
            assert answer["id"] == state.gnubg_id(), where
        else:  # the match goes on: we are at the next game's opening; gnubg holds the finished game
            assert gnubg_fields.game_state in (GAME_OVER, GAME_DROP) and gnubg_fields.score == state.score, where
    assert min(compared.values()) >= 2, compared


def test_the_cubeless_game_reads_a_combined_id_that_fits_it():
    g = games.make("backgammon")
    s = g.parse_position("4HPwATDgc/ABMA:" + GNUBG_NO_JACOBY)  # money, cube centred, player 1 on roll, 2-1
    assert s.turn == 1 and s.dice == (2, 1) and s.position_id() == "4HPwATDgc/ABMA"
    with pytest.raises(NotationError, match=r"7-point match: use games.make\('backgammon', match=7\)"):
        g.parse_position("AQAAAMD/BwMAAA:" + GNUBG_DOUBLED)
    with pytest.raises(NotationError, match="cube turned"):
        g.parse_position("APD/wQABAAAAAA:QRkAAAAAAAAA")
