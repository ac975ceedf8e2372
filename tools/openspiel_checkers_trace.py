"""Record OpenSpiel's legal checkers decisions along random games, as a fixture for our tests.

Run with a scratch venv that has open-spiel (never a project dependency):
    python3 -m venv OSVENV && OSVENV/bin/pip install open-spiel
    OSVENV/bin/python tools/openspiel_checkers_trace.py --games 2000 --keep 6 \
        --out tests/games/checkers/data/openspiel_checkers_games.json
Writes the fixture of tests/games/checkers/test_openspiel_oracle.py.
OpenSpiel draws its board with its first player ('o', kings '8') at the bottom on a1, c1, ...;
turned half a circle that is our Black on squares 1-12, so a cell (file f, rank k) is our
row k - 1, column 7 - f, square row * 4 + column // 2 + 1. Of the random games, the ones won
(not drawn) with the most decisions while a king is on the board are kept, since OpenSpiel's
draw rule differs from ours. This file does not import the project.
"""

import argparse
import json
import random

import pyspiel


def square(cell: str) -> int:
    """Our square number of an OpenSpiel cell name such as 'a3'."""
    f, k = ord(cell[0]) - ord("a"), int(cell[1])
    row, col = k - 1, 7 - f
    return row * 4 + col // 2 + 1


def play(game, seed: int) -> dict:
    """One uniformly random game: each step's legal (from-to) decisions and the one played."""
    rng = random.Random(seed)
    state = game.new_initial_state()
    steps, king_steps = [], 0
    while not state.is_terminal():
        legal = state.legal_actions()
        names = {a: state.action_to_string(a) for a in legal}
        moves = sorted((square(n[:2]), square(n[2:4])) for n in names.values())
        action = rng.choice(legal)
        played = names[action]
        king_steps += any(ch in str(state) for ch in "8*")
        steps.append(" ".join(f"{a}-{b}" for a, b in moves) + f" | {square(played[:2])}-{square(played[2:4])}")
        state.apply_action(action)
    return {"seed": seed, "returns": state.returns(), "king_steps": king_steps, "steps": steps}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=2000)
    parser.add_argument("--keep", type=int, default=6)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    game = pyspiel.load_game("checkers")
    played = [play(game, seed) for seed in range(args.games)]
    won = [g for g in played if g["returns"][0] != 0]
    won.sort(key=lambda g: (-g["king_steps"], g["seed"]))
    kept = sorted(won[: args.keep], key=lambda g: g["seed"])
    doc = {
        "source": "OpenSpiel 'checkers', uniformly random games (random.Random(seed).choice over legal_actions()); "
        "squares in the standard 1-32 numbering; each step: the legal (from-to) decisions | the one played",
        "games": kept,
    }
    with open(args.out, "w") as f:
        json.dump(doc, f, indent=0)
    print(f"kept {len(kept)} games, {sum(len(g['steps']) for g in kept)} steps, seeds {[g['seed'] for g in kept]}")
