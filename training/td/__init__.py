"""TD(λ) self-play over afterstates, TD-Gammon style: one value network, eligibility traces, any game.

Modules, one job each: `config` (TDConfig), `heads` (what the outputs mean), `network` (the
numpy MLP on one flat buffer, hand-derived backprop), `lookahead` (afterstates, 0-ply and 1-ply
move choice), `learner` (the TD(λ) update), `game` (one self-play game), `workers` (parallel
self-play with weight averaging), `checkpoint`, `loop` (`train`) and `agent` (`td:PATH`).

Perspective convention. The network reads `afterstate.observation(mover)` — the position just
after a complete play, seen by the player who made it — and its outputs are from that
player's view. Learning is TD(λ) on the *player-0 view* of those outputs, u = offset + sign·v[perm]
(identity for player 0; 1 − v for one output, wins and losses swapped for `levels`), so one
trace runs through the whole game across both players' plays, exactly as with a network that
always takes one colour's view (Tesauro). Targets: the actual outcome, from player 0's view.
"""

from training.td.agent import TDAgent, load_agent
from training.td.checkpoint import (
    BUILTIN,
    ENCODING,
    KIND,
    ensemble_networks,
    export_network,
    load_checkpoint,
    restore_run,
    save_checkpoint,
)
from training.td.config import ACTIVATIONS, HEADS, TDConfig, field_docs
from training.td.game import random_start, self_play_game, start_states
from training.td.heads import Head
from training.td.learner import TDLambda
from training.td.lookahead import (
    afterstates,
    best_index,
    encode,
    evaluate_afterstates,
    evaluate_states,
    lookahead_equity,
    reply_equity,
)
from training.td.loop import eval_request, label, match_metrics, train
from training.td.network import TDNetwork, build_network, input_size, split_flat
from training.threads import single_threaded

__all__ = [
    "ACTIVATIONS",
    "BUILTIN",
    "ENCODING",
    "HEADS",
    "KIND",
    "Head",
    "TDAgent",
    "TDConfig",
    "TDLambda",
    "TDNetwork",
    "afterstates",
    "best_index",
    "build_network",
    "encode",
    "eval_request",
    "evaluate_afterstates",
    "evaluate_states",
    "ensemble_networks",
    "export_network",
    "field_docs",
    "input_size",
    "label",
    "load_agent",
    "load_checkpoint",
    "lookahead_equity",
    "match_metrics",
    "random_start",
    "reply_equity",
    "restore_run",
    "save_checkpoint",
    "self_play_game",
    "single_threaded",
    "split_flat",
    "start_states",
    "train",
]
