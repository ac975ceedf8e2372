"""The match runner: records, colour alternation, duplicate seeds, reproducibility."""

import pytest

import games
from games import IllegalActionError
from games.agent import Agent, RandomAgent
from mcts.minimax import MinimaxAgent
from selfplay.arena.match import pair_seed, play_game, play_match

GAME = games.make("tictactoe")


def test_play_game_records_moves_in_notation_and_the_result():
    record = play_game(GAME, (MinimaxAgent(0), MinimaxAgent(1)), seed=0, opening=[4, 0])
    assert record.moves[:2] == ["b2", "a3"] and record.opening == ["b2", "a3"]
    assert record.result == "1/2-1/2" and record.payoffs == (0.0, 0.0)
    assert len(record.moves) == 9 and len(record.actions) == 9
    assert record.num_decisions == 7 and all(t >= 0 for t in record.move_seconds)
    assert record.players == [0, 1, 0, 1, 0, 1, 0, 1, 0]
    replay = GAME.initial_state()
    for a in record.actions:
        replay = replay.apply(a)
    assert replay.is_terminal()


def test_play_match_alternates_colours_and_counts_from_a():
    result = play_match(GAME, MinimaxAgent(0), RandomAgent(1), n_games=10, seed=3)
    assert result.a_player == [0, 1] * 5
    assert [r.agents[0] for r in result.records] == ["MinimaxAgent", "RandomAgent"] * 5
    assert result.losses == 0 and result.wins + result.draws == 10
    assert result.score == (result.wins + 0.5 * result.draws) / 10
    wins_as = result.by_colour()
    assert sum(w for w, _, _ in wins_as.values()) == result.wins
    assert "MinimaxAgent vs RandomAgent" in result.summary()


def test_colour_swapped_pairs_share_seed_and_opening():
    result = play_match(GAME, RandomAgent(0), RandomAgent(1), n_games=4, seed=9, openings=[[4], [0]])
    seeds = [r.seed for r in result.records]
    assert seeds[0] == seeds[1] == pair_seed(9, 0) and seeds[2] == seeds[3] == pair_seed(9, 1) != seeds[0]
    assert [r.moves[0] for r in result.records] == ["b2", "b2", "a3", "a3"]


def test_match_is_reproducible_from_seeds():
    def run():
        return [r.moves for r in play_match(GAME, RandomAgent(5), RandomAgent(6), 6, seed=2).records]

    assert run() == run()


def test_an_agent_playing_an_illegal_move_is_named():
    class Cheater(Agent):
        spec = "cheater"

        def act(self, state):
            return 4  # b2, taken after the first game move

    with pytest.raises(IllegalActionError, match="agent 'cheater' \\(player 1\\)"):
        play_game(GAME, (MinimaxAgent(0), Cheater()), seed=0, opening=[4])


def test_store_receives_every_record():
    class ListStore:
        def __init__(self):
            self.records = []

        def record(self, r):
            self.records.append(r)

    store = ListStore()
    play_match(GAME, RandomAgent(0), RandomAgent(1), 5, seed=0, store=store)
    assert len(store.records) == 5
