"""Arena records as game records: the tags the arena adds, the PDN file `selfplay arena export` writes."""

import hashlib
from types import SimpleNamespace

import games
from games.base import split_turns
from games.checkers import pdn
from games.testing import random_playout
from selfplay.arena.export import export_records, record_tags

PDN_GAME = games.make("checkers")  # the game whose records pdn reads and writes

GAME = games.make("checkers")


def finished(seed: int, index: int | None) -> SimpleNamespace:
    """A random game as an arena record, with its real result."""
    _, actions = random_playout(GAME, seed)
    final = GAME.initial_state()
    for a in actions:
        final = final.apply(a)
    result = {0: "1-0", 1: "0-1", -1: "1/2-1/2"}[final.winner()]
    return SimpleNamespace(
        actions=actions,
        agents=("alphabeta:depth=4", "random"),
        result=result,
        seed=seed,
        started="2026-12-12T09:00:00Z",
        game_index=index,
        forfeit=None,
    )


def forfeited_in_a_jump() -> tuple[SimpleNamespace, list[int], int]:
    """A record that stops one step into a multi-jump: (record, all steps, complete turns kept)."""
    for seed in range(100):
        _, steps = random_playout(GAME, seed)
        turns = split_turns(GAME.initial_state(), steps)
        long = [i for i, (_, t) in enumerate(turns) if len(t) > 1]
        if long:
            break
    cut = sum(len(t) for _, t in turns[: long[0]])
    record = SimpleNamespace(actions=steps[: cut + 1], agents=("a", "b"), result="1-0", seed=1, forfeit="illegal move")
    return record, steps[:cut], long[0]


def test_an_arena_record_becomes_a_pdn_game(tmp_path):
    record = finished(11, None)
    text = GAME.record_text(record.actions, tags=record_tags(GAME, record))
    assert '[Black "alphabeta:depth=4"]' in text and '[Date "2026.12.12"]' in text
    assert '[Round "?"]' in text and text.rstrip().endswith(record.result)
    assert pdn.reads(text, PDN_GAME)[0].actions() == record.actions
    # a forfeit inside a multi-jump: the complete turns are kept, the forfeit is tagged
    broken, kept, n_turns = forfeited_in_a_jump()
    path = tmp_path / "broken.pdn"
    assert export_records(GAME, [broken], path) == 1
    (back,) = pdn.read(path, PDN_GAME)
    assert back.actions() == kept and len(back.moves) == n_turns
    assert back.tags["Termination"] == "forfeit: illegal move" and back.result == "1-0"


def test_the_exported_file_is_the_one_written_before_the_layering_step(tmp_path):
    # sha256 of the file `games.checkers.pdn.export` wrote for these records (commit 6849408).
    records = [finished(11, 0), finished(12, 1), forfeited_in_a_jump()[0]]
    _, steps = random_playout(GAME, 0)
    records.append(
        SimpleNamespace(
            actions=steps[:7], agents=('a "q"', "b\\"), result="*", seed=5, started="", game_index=None, forfeit=None
        )
    )
    path = tmp_path / "games.pdn"
    assert export_records(GAME, records, path) == 4
    assert hashlib.sha256(path.read_bytes()).hexdigest() == (
        "dd777136ce8d2b72d1dfdaeb742bbb744316b621414f2919e88d3e2daa532385"
    )


def test_pdn_replays_on_the_game_it_is_given():
    """The PDN reader takes its game (it never builds one: the game's module imports the reader, not back)."""
    (record,) = pdn.reads('[Event "x"]\n\n1. 11-15 23-19 *\n', PDN_GAME)
    assert record.start().game is PDN_GAME and record.final_state().game is PDN_GAME
    assert [record.start().action_to_string(a) for a in record.actions()[:1]] == ["11-15"]
