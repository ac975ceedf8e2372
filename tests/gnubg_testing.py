"""What the tests that run GNU Backgammon share: the skip marker (the `gnubg` fixture is in conftest.py)."""

import pytest

from selfplay.baselines.gnubg import find_gnubg

needs_gnubg = pytest.mark.skipif(find_gnubg() is None, reason="GNU Backgammon (gnubg) is not installed")
