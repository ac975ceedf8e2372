"""Record what the platform plays and learns, so a refactor can be shown to change nothing.

    python benchmarks/layering_reference.py OUT_DIR            # runs everything into OUT_DIR, writes OUT_DIR/digest.json
    python benchmarks/layering_reference.py --compare A B      # compares two digests, names every difference

Run through the CLI only (`python -m selfplay ...`), so the same script measures any commit:
a fixed-seed arena gauntlet per game with every shipped network in it (moves, results and payoffs
of every stored game), a backgammon money session with the cube and a 5-point match, a
2-iteration AlphaZero tic-tac-toe run (every checkpoint's tensors), a 2,000-game TD tic-tac-toe
run and a 60-game TD backgammon run (the weights). Agent identities lose their checkpoint hash (a checkpoint holds
the code's git revision, so its file bytes change with every commit while its tensors do not).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

GAUNTLETS = {
    "tictactoe": [
        "random", "minimax", "alphabeta:depth=2", "mcts:sims=50", "az:models/az-tictactoe.pt,sims=20",
        "dqn:models/dqn-tictactoe.pt", "ppo:models/ppo-tictactoe.pt",
    ],
    "checkers": [
        "random", "alphabeta:depth=2", "mcts:sims=50", "az:models/az-checkers.pt,sims=20",
        "dqn:models/dqn-checkers.pt", "ppo:models/ppo-checkers.pt",
    ],
    "backgammon": ["random", "alphabeta:depth=2", "mcts:sims=50", "pubeval", "td:builtin"],
}  # fmt: skip
GAMES_PER_PAIRING = {"tictactoe": 4, "checkers": 2, "backgammon": 2}
# Cube play: a money session and a 5-point match between the shipped net at 0-ply and pubeval.
CUBE_ARENAS = {
    "money": ("backgammon,cube=money", ["td:builtin,ply=0", "pubeval", "random"], 4),
    "match5": ("backgammon,match=5", ["td:builtin,ply=0", "pubeval"], 2),
}


def sh(*args: str) -> None:
    """Run `python -m selfplay ARGS`, failing loudly."""
    cmd = [sys.executable, "-m", "selfplay", *args]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def strip_identity(name: str) -> str:
    """An agent name without its '#hash' and without the run folder's absolute prefix."""
    name = re.sub(r"#[0-9a-f]{8}$", "", name)
    return re.sub(r"^(\w+:).*?/(checkpoints/|models/)", r"\1\2", name)


def db_digest(path: Path) -> list[list]:
    """Every stored game without times: (run-less pairing, index, agents, seed, opening, moves, payoffs, result)."""
    con = sqlite3.connect(path)
    rows = con.execute(
        "SELECT pairing, game_index, agent0, agent1, seed, opening, moves, actions, payoff0, payoff1, result, forfeit"
        " FROM games ORDER BY agent0, agent1, pairing, game_index, seed"
    ).fetchall()
    con.close()
    out = [[r[0], r[1], strip_identity(r[2]), strip_identity(r[3]), *r[4:]] for r in rows]
    return sorted(out, key=json.dumps)


def tensor_digest(path: Path) -> dict[str, str]:
    """sha256 of each tensor of a checkpoint's model (and of its saved best model / traces)."""
    import torch

    payload = torch.load(path, map_location="cpu", weights_only=True)
    out = {}
    for k, v in sorted(payload["model"].items()):
        out[k] = hashlib.sha256(v.contiguous().numpy().tobytes()).hexdigest()[:16]
    extra = payload.get("extra") or {}
    for k, v in sorted((extra.get("best_model") or {}).items()):
        out["best/" + k] = hashlib.sha256(v.contiguous().numpy().tobytes()).hexdigest()[:16]
    for i, v in enumerate(extra.get("traces") or []):
        out[f"trace/{i}"] = hashlib.sha256(v.contiguous().numpy().tobytes()).hexdigest()[:16]
    out["step"] = str(payload.get("step"))
    return out


def record(out: Path) -> dict:
    """Run the reference jobs into `out` and return their digest."""
    out.mkdir(parents=True, exist_ok=True)
    digest: dict = {}
    for game, agents in GAUNTLETS.items():
        db = out / f"arena-{game}.sqlite"
        sh("arena", "--game", game, "--agents", *agents, "--games", str(GAMES_PER_PAIRING[game]), "--seed", "11",
           "--db", str(db), "--no-progress")  # fmt: skip
        digest[f"arena/{game}"] = db_digest(db)
    for name, (game, agents, games) in CUBE_ARENAS.items():
        db = out / f"arena-{name}.sqlite"
        sh("arena", "--game", game, "--agents", *agents, "--games", str(games), "--seed", "11", "--db", str(db),
           "--no-progress")  # fmt: skip
        digest[f"arena/{name}"] = db_digest(db)
    az = out / "az-ttt"
    sh("train", "alphazero", "--game", "tictactoe", "--out", str(az), "--set", "iterations=2",
       "--set", "selfplay.games=40", "--set", "train.steps=20", "--no-progress")  # fmt: skip
    for ckpt in sorted(az.rglob("*.pt")):
        digest[f"az/{ckpt.relative_to(az).as_posix()}"] = tensor_digest(ckpt)
    digest["az/arena"] = db_digest(az / "arena.sqlite")
    td = out / "td-ttt"
    sh("train", "td", "--game", "tictactoe", "--config", "configs/td-tictactoe.toml", "--out", str(td),
       "--games", "2000", "--eval-every", "1000", "--eval-games", "20", "--db", str(out / "td-arena.sqlite"),
       "--no-progress")  # fmt: skip
    for ckpt in sorted(td.rglob("*.pt")):
        digest[f"td/{ckpt.relative_to(td).as_posix()}"] = tensor_digest(ckpt)
    tdb = out / "td-bg"
    sh("train", "td", "--game", "backgammon,features=extended", "--config", "configs/td-backgammon.toml",
       "--out", str(tdb), "--games", "60", "--eval-every", "60", "--eval-games", "2", "--set", 'eval_opponents=["pubeval"]',
       "--db", str(out / "td-bg-arena.sqlite"), "--no-progress")  # fmt: skip
    for ckpt in sorted(tdb.rglob("*.pt")):
        digest[f"td-bg/{ckpt.relative_to(tdb).as_posix()}"] = tensor_digest(ckpt)
    digest["td-bg/arena"] = db_digest(out / "td-bg-arena.sqlite")
    (out / "digest.json").write_text(json.dumps(digest, indent=1, sort_keys=True))
    return digest


def compare(a: Path, b: Path) -> int:
    """Print every key whose digest differs; 0 when none does."""
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    bad = 0
    for key in sorted(set(da) | set(db)):
        if da.get(key) != db.get(key):
            bad += 1
            print(f"DIFFERENT: {key}")
    print(f"{len(set(da) | set(db)) - bad} identical, {bad} different")
    return 1 if bad else 0


def main() -> int:
    """Record into OUT, or --compare two digests."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", type=Path)
    p.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"))
    args = p.parse_args()
    if args.compare:
        return compare(*args.compare)
    if args.out is None:
        p.error("give OUT or --compare A B")
    record(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
