"""TD(λ) self-play throughput on one core, and where the time goes (engine vs network vs update).

    .venv/bin/python benchmarks/td_speed.py --game backgammon --games 200 [--checkpoint runs/bg-td/latest.pt]
    .venv/bin/python benchmarks/td_speed.py --game backgammon,features=hand --hidden 128 --outputs levels

Plays greedy self-play games with learning (training/td/game.py's own loop, instrumented), and prints
turns per CPU second (process time, so a busy shared machine does not distort it) with the share of time in afterstate enumeration, observation encoding, the batched
forward pass and the TD(λ) update. A trained checkpoint gives realistic game lengths.
"""

from __future__ import annotations

import argparse
import random
import time

import numpy as np

from games.base import sample_outcome
from games.spec import make_game
from training import td


def main() -> None:
    """Run the instrumented loop and print one line per measurement."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--game", default="backgammon", help="a game spec, e.g. backgammon,features=hand")
    ap.add_argument("--games", type=int, default=200)
    ap.add_argument("--checkpoint", default=None, help="start from this td checkpoint's network")
    ap.add_argument("--hidden", type=int, default=80)
    ap.add_argument("--outputs", default="win", help="value head of a fresh network: win, value or levels")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    td.single_threaded()
    game = make_game(args.game)
    if args.checkpoint:
        net, head, cfg, _ = td.load_checkpoint(args.checkpoint, game)
    else:
        cfg = td.TDConfig(hidden=[args.hidden], outputs=args.outputs, seed=args.seed)
        net, head = td.build_network(game, cfg)
    learner = td.TDLambda(net, head, cfg.lam, cfg.gamma)
    rng = random.Random(args.seed)
    clock = {"enumerate": 0.0, "encode": 0.0, "forward": 0.0, "update": 0.0}
    sample: list = []  # (afterstates, mover) of the first turns, to time encodings side by side afterwards
    turns = afterstates = 0
    t_all, w_all = time.process_time(), time.perf_counter()
    for _ in range(args.games):
        learner.reset()
        state = game.initial_state()
        while not state.is_terminal():
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
                continue
            mover = state.current_player
            t0 = time.process_time()
            ts = td.afterstates(state)
            t1 = time.process_time()
            X = td.encode([t.afterstate for t in ts], mover, net.encoder)
            t2 = time.process_time()
            if len(sample) < 3000:
                sample.append(([t.afterstate for t in ts], mover))
            acts = net.forward_np(X)
            eq = head.equity(acts[-1])
            for i, t in enumerate(ts):
                if t.afterstate.is_terminal():
                    eq[i] = head.terminal_equity(t.afterstate.returns()[mover])
            i = td.best_index(eq, rng)
            t3 = time.process_time()
            state = ts[i].afterstate
            if state.is_terminal():
                learner.finish(state.returns()[0], cfg.alpha)
            else:
                learner.step(acts, i, mover, cfg.alpha)
            t4 = time.process_time()
            clock["enumerate"] += t1 - t0
            clock["encode"] += t2 - t1
            clock["forward"] += t3 - t2
            clock["update"] += t4 - t3
            turns += 1
            afterstates += len(ts)
    wall = time.process_time() - t_all  # CPU seconds: one core's work, whatever else shares the machine
    elapsed = time.perf_counter() - w_all
    print(
        f"{game.name}: {args.games} games, {turns} turns, {afterstates / turns:.1f} afterstates/turn, net {net.sizes}"
    )
    print(
        f"  {turns / wall:,.0f} turns per CPU second ({args.games / wall:.1f} games/s; {wall:.1f} CPU s in {elapsed:.1f} s wall)"
    )
    for k, v in clock.items():
        print(f"  {k:<9} {1e6 * v / turns:7.1f} us/turn  {100 * v / wall:5.1f} %")
    engine = clock["enumerate"] + clock["encode"]
    print(f"  learner alone (forward + update): {turns / (clock['forward'] + clock['update']):,.0f} turns/s;")
    print(f"  engine alone (plays + observation): {turns / engine:,.0f} turns/s")
    # the trainer's own, uninstrumented loop (training.td.self_play_game) on the same network
    t0, w0, loop_turns = time.process_time(), time.perf_counter(), 0
    for _ in range(args.games):
        loop_turns += td.self_play_game(game, net, head, learner, cfg, rng, cfg.alpha)
    cpu, elapsed = time.process_time() - t0, time.perf_counter() - w0
    print(
        f"  self_play_game: {loop_turns} turns, {loop_turns / cpu:,.0f} turns per CPU second ({loop_turns / elapsed:,.0f} wall)"
    )
    # the batched encoder (game.observations, what td.encode calls) against stacking observation()
    t0 = time.process_time()
    for states, mover in sample:
        np.stack([s.observation(mover).ravel() for s in states])
    t1 = time.process_time()
    for states, mover in sample:
        td.encode(states, mover, net.encoder)
    t2 = time.process_time()
    print(
        f"  encode per turn: stacked observation() {1e6 * (t1 - t0) / len(sample):.1f} us,"
        f" game.observations {1e6 * (t2 - t1) / len(sample):.1f} us"
    )


if __name__ == "__main__":
    main()
