"""The gnubg driver and agent: real gnubg where installed, clear errors where it is not (or dies, or hangs)."""

import os
import random
import stat

import pytest

import games
from games.backgammon import START_POSITION_ID, action_id
from games.base import sample_outcome
from selfplay.agents import AgentSpecError, make_agent
from selfplay.baselines.gnubg import Gnubg, GnubgAgent, GnubgError, gnubg_board, play_from_move
from tests.gnubg_testing import needs_gnubg

G = games.make("backgammon")


@needs_gnubg
@pytest.mark.parametrize(
    "dice, play", [((3, 1), "8/5 6/5"), ((4, 2), "8/4 6/4"), ((6, 1), "13/7 8/7"), ((6, 5), "24/13")]
)
def test_gnubg_plays_the_standard_opening_moves(gnubg, dice, play):
    agent = GnubgAgent(gnubg=gnubg)
    state = G.from_position_id(START_POSITION_ID, dice=dice)
    assert state.format_play(agent.choose_play(state)) == play


@needs_gnubg
def test_gnubg_reads_our_position_ids_as_we_do(gnubg):
    rng = random.Random(5)
    state = G.initial_state()
    checked = 0
    while not state.is_terminal():
        if state.is_chance():
            if state.turn >= 0:
                mover = state.turn
                board = gnubg.board(state.position_id())
                assert board == [list(state.boards[1 - mover][1:]), list(state.boards[mover][1:])]
                assert board == gnubg_board(state)
                checked += 1
            state = state.apply(sample_outcome(state, rng))
        else:
            state = state.apply(rng.choice(state.legal_actions()))
    assert checked > 20
    assert gnubg.board("/38AAAAKAAAAAA") == [[15] + [0] * 24, [0, 1, 1] + [0] * 22]


@needs_gnubg
def test_gnubg_agent_plays_whole_games_against_pubeval(gnubg):
    rng = random.Random(1)
    agents = [GnubgAgent(gnubg=gnubg), make_agent("pubeval", G)]
    state = G.initial_state()
    decisions = 0
    while not state.is_terminal():
        if state.is_chance():
            state = state.apply(sample_outcome(state, rng))
        else:
            state = state.apply(agents[state.current_player].act(state))
            decisions += 1
    assert decisions > 20 and state.points() in (1, 2, 3)


@needs_gnubg
def test_gnubg_agent_finishes_a_turn_someone_else_began(gnubg):
    agent = GnubgAgent(gnubg=gnubg)
    state = G.from_position_id(START_POSITION_ID, dice=(6, 5)).apply(action_id(24, 6))  # 24/18 played
    play = agent.choose_play(state)
    assert games.apply_all(state, play).is_chance()


@needs_gnubg
def test_levels_and_plies_make_agents():
    for spec in ("gnubg", "gnubg:ply=0", "gnubg:ply=1", "gnubg:level=beginner", "gnubg:level=expert"):
        agent = make_agent(spec, G, seed=0)
        try:
            state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
            assert agent.act(state) in state.legal_actions()
        finally:
            agent.close()


def test_bad_specs_are_clear_errors():
    with pytest.raises(AgentSpecError, match="levels: beginner, casual, intermediate, advanced, expert"):
        make_agent("gnubg:level=godlike", G)
    with pytest.raises(AgentSpecError, match="not both"):
        make_agent("gnubg:ply=0,level=expert", G)
    with pytest.raises(AgentSpecError, match="ply must be"):
        make_agent("gnubg:ply=7", G)
    with pytest.raises(AgentSpecError, match="backgammon only"):
        make_agent("gnubg", games.make("tictactoe"))


def test_a_move_that_is_not_legal_here_is_rejected():
    state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    assert len(play_from_move(state, [8, 5, 6, 5])) == 2
    with pytest.raises(GnubgError, match="not a legal play"):
        play_from_move(state, [13, 10, 13, 10])  # 13/10(2) needs 3-3
    with pytest.raises(GnubgError, match="impossible"):
        play_from_move(state, [9, 6, 6, 5])  # no checker on 9


def test_missing_gnubg_is_a_one_line_error():
    with pytest.raises(GnubgError, match="apt-get install gnubg") as err:
        Gnubg(binary="/nonexistent/gnubg")
    assert "\n" not in str(err.value)


def _fake_binary(tmp_path, body):
    path = tmp_path / "fake-gnubg"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def test_a_gnubg_that_never_answers_times_out(tmp_path):
    with pytest.raises(GnubgError, match="did not answer within 0.5 s"):
        Gnubg(binary=_fake_binary(tmp_path, "exec sleep 30"), start_timeout=0.5)


def test_a_gnubg_that_exits_at_once_is_reported(tmp_path):
    with pytest.raises(GnubgError, match=r"gnubg exited \(status 3\): no net"):
        Gnubg(binary=_fake_binary(tmp_path, "echo 'no net' >&2; exit 3"))


@needs_gnubg
def test_a_killed_gnubg_is_an_error_and_close_ends_the_process():
    g = Gnubg()
    assert g.request({"op": "ping"}) == {"ok": True}
    os.kill(g._proc.pid, 9)
    with pytest.raises(GnubgError, match="gnubg (exited|is not running)"):
        g.request({"op": "ping"})
    assert g.closed
    h = Gnubg()
    proc = h._proc
    h.close()
    assert proc.poll() is not None and h.closed
