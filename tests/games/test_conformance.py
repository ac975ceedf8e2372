"""The conformance suite on every registered game: the interface contract holds."""

import pytest

import games
from games.testing import ConformanceError, check_game


@pytest.mark.parametrize("name", games.names())
def test_every_game_passes_the_conformance_suite(name):
    report = check_game(games.make(name), n_games=20, seed=1)
    assert report["games"] == 20 and report["decisions"] > 0


def test_conformance_suite_catches_a_mutating_apply():
    game = games.make("tictactoe")

    class Mutating(type(game.initial_state())):
        __slots__ = ()

        def apply(self, action):
            child = super().apply(action)
            if self.x | self.o:
                self.x |= 1 << action  # the bug: the parent changes
            return Mutating(self.game, child.x, child.o)

    class BrokenGame(type(game)):
        def initial_state(self):
            return Mutating(self, 0, 0)

    with pytest.raises(ConformanceError, match="changed the state"):
        check_game(BrokenGame(), n_games=3, seed=0)


def test_conformance_suite_catches_unsorted_legal_actions():
    game = games.make("tictactoe")

    class Unsorted(type(game.initial_state())):
        __slots__ = ()

        def legal_actions(self):
            return sorted(super().legal_actions(), reverse=True)

        def apply(self, action):
            child = super().apply(action)
            return Unsorted(self.game, child.x, child.o)

    class BrokenGame(type(game)):
        def initial_state(self):
            return Unsorted(self, 0, 0)

    with pytest.raises(ConformanceError, match="sorted"):
        check_game(BrokenGame(), n_games=2, seed=0)


def test_conformance_suite_catches_a_batched_observations_that_disagrees():
    game = games.make("backgammon")

    class OffByBar(type(game)):
        def observations(self, states, player):
            out = super().observations(states, player)
            out[:, 192] *= 2  # the bug: the bar unit scaled twice over
            return out

    broken = OffByBar()
    with pytest.raises(ConformanceError, match="observations"):
        check_game(broken, n_games=30, seed=0)
