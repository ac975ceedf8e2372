"""AlphaZero network inference on the CPU: µs per position by batch size for each way of running the network.

    .venv/bin/python benchmarks/alphazero_inference.py --checkpoint models/az-checkers.pt
    # with ONNX Runtime as well (never a dependency of the project): a scratch venv with onnxruntime, onnx
    # and onnxscript, and this checkout's venv on PYTHONPATH for torch:
    PYTHONPATH=.:.venv/lib/python3.11/site-packages ORTVENV/bin/python benchmarks/alphazero_inference.py ...

Positions: random playouts from the start (seeded), real boards. Variants: the module as trained
(eager, `training.alphazero.net.forward`), `InferenceNet` at fp32 and at bf16 (bf16_min_batch 1, to
show every batch size), and ONNX Runtime on the exported network when it imports. One thread, CPU time,
the median of --repeat interleaved rounds.
"""

from __future__ import annotations

import argparse
import io
import random
import statistics
import time

import numpy as np
import torch

import games
from training.alphazero.agent import load_network
from training.alphazero.net import InferenceNet, PolicyValueNet, encode, forward
from training.threads import torch_threads


def random_positions(game: games.Game, n: int, seed: int, moves: tuple[int, int], choices: int = 1) -> list:
    """n decision positions from seeded random playouts of moves[0]..moves[1] moves, each with >= `choices` moves."""
    rng = random.Random(seed)
    states = []
    while len(states) < n:
        s = game.initial_state()
        for _ in range(rng.randint(*moves)):
            if s.is_terminal() or s.is_chance():
                break
            s = s.apply(rng.choice(s.legal_actions()))
        if not s.is_terminal() and not s.is_chance() and len(s.legal_actions()) >= choices:
            states.append(s)
    return states


def onnx_runtime(net: PolicyValueNet, obs: np.ndarray, mask: np.ndarray):  # noqa: ANN201
    """An ONNX Runtime session of `net` as a function (obs, mask) -> (priors, values), or None without it."""
    try:
        import onnxruntime as ort
    except ImportError:
        return None

    class Softmaxed(torch.nn.Module):
        def __init__(self, inner: PolicyValueNet):
            super().__init__()
            self.inner = inner

        def forward(self, x: torch.Tensor, m: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            logits, value = self.inner(x, m)
            return torch.softmax(logits, -1), value

    buf = io.BytesIO()
    axes = {name: {0: "batch"} for name in ("obs", "mask", "priors", "value")}
    example = (torch.from_numpy(obs[:4]), torch.from_numpy(mask[:4]))
    torch.onnx.export(Softmaxed(net).eval(), example, buf, input_names=["obs", "mask"],
                      output_names=["priors", "value"], dynamic_axes=axes, dynamo=False)  # fmt: skip
    net.eval()  # the exporter leaves the module in training mode
    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    session = ort.InferenceSession(buf.getvalue(), options, providers=["CPUExecutionProvider"])

    def run(o: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, v = session.run(None, {"obs": o, "mask": m})
        return p, v.astype(np.float64)

    return run


def main() -> None:
    """Print the agreement with the eager network and the table of µs per position."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", required=True, help="an alphazero checkpoint")
    p.add_argument("--game", default="checkers", help="its game (default checkers)")
    p.add_argument("--positions", type=int, default=2000)
    p.add_argument("--batches", default="1,4,10,16,32,64", help="batch sizes (comma-separated)")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch_threads(1)
    game = games.make(args.game)
    net, _ = load_network(args.checkpoint, game)
    states = random_positions(game, args.positions, args.seed, moves=(0, 80))
    obs, mask = encode(states)
    cpu = torch.device("cpu")
    variants = {
        "eager": lambda o, m: forward(net, cpu, o, m),
        "InferenceNet fp32": InferenceNet(net, "cpu", "fp32"),
        "InferenceNet bf16": InferenceNet(net, "cpu", "bf16", bf16_min_batch=1),
    }
    ort_run = onnx_runtime(net, obs, mask)
    if ort_run is not None:
        variants["onnxruntime"] = ort_run
    ref_p, ref_v = variants["eager"](obs[:256], mask[:256])
    for name, f in variants.items():
        q, v = f(obs[:256], mask[:256])
        print(f"{name}: max |prior difference| {np.abs(q - ref_p).max():.1e}, max |value difference| "
              f"{np.abs(v - ref_v).max():.1e} against eager (256 positions in one batch)")  # fmt: skip
    batches = [int(b) for b in args.batches.split(",")]
    times: dict[tuple[int, str], list[float]] = {}
    pick = np.random.default_rng(args.seed)
    for _ in range(args.repeat):
        for b in batches:
            for name, f in variants.items():
                n = max(10, 1000 // b)
                starts = pick.integers(0, len(obs) - b, n)
                t0 = time.process_time()
                for i in starts:
                    f(obs[i : i + b], mask[i : i + b])
                times.setdefault((b, name), []).append((time.process_time() - t0) / (n * b) * 1e6)
    print(f"µs per position, CPU time, median of {args.repeat}:")
    print("| batch | " + " | ".join(variants) + " |")
    print("|---:|" + "---:|" * len(variants))
    for b in batches:
        print(f"| {b} | " + " | ".join(f"{statistics.median(times[(b, n)]):.0f}" for n in variants) + " |")


if __name__ == "__main__":
    main()
