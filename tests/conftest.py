"""Fixtures shared by test modules."""

import pytest

from training.threads import torch_threads


@pytest.fixture
def one_torch_thread():
    """Tiny networks: one thread is fastest, and several only contend on a shared machine."""
    threads = torch_threads(1)
    yield
    torch_threads(threads)


@pytest.fixture(scope="module")
def gnubg():
    """One GNU Backgammon process per test module (skips the test without gnubg)."""
    from selfplay.baselines.gnubg import Gnubg, find_gnubg

    if find_gnubg() is None:
        pytest.skip("GNU Backgammon (gnubg) is not installed")
    with Gnubg() as g:
        yield g
