"""Checkpoints: atomic round trip, and one-line errors for every kind of bad file."""

import pytest
import torch

from training.checkpoints import CheckpointError, load, save


def test_round_trip_keeps_model_config_and_extra(tmp_path):
    model = {"w": torch.arange(6.0).reshape(2, 3)}
    path = save(tmp_path / "c" / "latest.pt", kind="td", game="tictactoe", model=model, config={"lam": 0.7}, step=12,
                extra={"rng": [1, 2, 3]})  # fmt: skip
    ckpt = load(path, kind="td", game="tictactoe")
    assert torch.equal(ckpt["model"]["w"], model["w"]) and ckpt["config"] == {"lam": 0.7}
    assert ckpt["step"] == 12 and ckpt["extra"] == {"rng": [1, 2, 3]} and ckpt["git_revision"]
    assert [p.name for p in path.parent.iterdir()] == ["latest.pt"]  # no temp file left
    assert path.stat().st_mode & 0o044  # readable by others, like any file the user writes


def test_wrong_game_or_kind_is_a_clear_error(tmp_path):
    path = save(tmp_path / "a.pt", kind="td", game="backgammon", model={}, config={}, step=0)
    with pytest.raises(CheckpointError, match="checkpoint for 'backgammon', not 'checkers'"):
        load(path, game="checkers")
    with pytest.raises(CheckpointError, match="is a 'td' checkpoint, expected 'alphazero'"):
        load(path, kind="alphazero")


@pytest.mark.parametrize("content", [b"", b"garbage" * 100, b"PK\x03\x04broken zip", b"hello world\n", b"abc"])
def test_corrupt_files_are_one_line_errors(tmp_path, content):
    path = tmp_path / "bad.pt"
    path.write_bytes(content)
    with pytest.raises(CheckpointError) as info:
        load(path)
    assert str(info.value) == f"not a selfplay checkpoint: {path}"


@pytest.mark.parametrize("kind", ["az", "td"])
@pytest.mark.parametrize("content", [b"hello world\n", b"abc"])
def test_non_checkpoint_files_given_to_agents_are_one_line_errors(tmp_path, capsys, kind, content):
    """Issue 16.10: `az:text.pt` / `td:abc.pt` say "not a selfplay checkpoint: PATH", no traceback."""
    from selfplay.cli import main

    path = tmp_path / "text.pt"
    path.write_bytes(content)
    argv = ["arena", "--game", "tictactoe", "--agents", f"{kind}:{path}", "random", "--db", str(tmp_path / "a.sqlite")]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == f"selfplay arena: error: not a selfplay checkpoint: {path}"
    assert main(["play", "--game", "tictactoe", "--opponent", f"{kind}:{path}"]) == 2
    assert capsys.readouterr().err.strip() == f"selfplay play: error: not a selfplay checkpoint: {path}"


def test_missing_file_and_foreign_torch_file(tmp_path):
    with pytest.raises(CheckpointError, match="no checkpoint file"):
        load(tmp_path / "nope.pt")
    torch.save({"weights": torch.ones(2)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a selfplay checkpoint: "):
        load(tmp_path / "other.pt")
