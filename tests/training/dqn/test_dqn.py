"""DQN (training/dqn/): masking, negamax n-step targets, prioritised replay, resume, the evaluate callback, agent, CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import games
from games import TERMINAL, Game, NotationError, State
from selfplay.agents import make_agent
from selfplay.cli import main
from training import checkpoints
from training.deeprl import encode, masked_argmax, masked_max
from training.dqn import DQNConfig, Replay, Trajectory, Transitions, make_qnet, nstep_transitions, td_targets, train
from training.dqn.play import play_games
from training.evaluation import EvalReport, MatchSummary
from training.run import RunFolder

TTT = games.make("tictactoe")


# --- a hand-built 3-move game: player 0 moves twice in a row (like a multi-jump), then player 1 once ---------
# p0's payoff PAYOFF[4a + 2b + c]. Values for the mover (minimax): after (a, b) p1 takes min over c;
# p0 at (a,) takes max over b; p0 at () takes max over a.
PAYOFF = (1, -1, 0, 0, -1, -1, 1, 1)


class ThreeMove(Game):
    """Three binary decisions: player 0, player 0 again, then player 1."""

    name = "threemove"
    num_actions = 3  # action 2 is never legal: masking must keep it out of every max and argmax
    observation_shape = (4,)
    max_game_length = 3

    def initial_state(self) -> ThreeMoveState:
        return ThreeMoveState(self, ())


class ThreeMoveState(State):
    def __init__(self, game: ThreeMove, moves: tuple[int, ...]):
        self.game, self.moves = game, moves

    @property
    def current_player(self) -> int:
        return (0, 0, 1, TERMINAL)[len(self.moves)]

    def legal_actions(self) -> list[int]:
        return [] if len(self.moves) == 3 else [0, 1]

    def apply(self, action: int) -> ThreeMoveState:
        if action not in self.legal_actions():
            raise self.illegal(action)
        return ThreeMoveState(self.game, self.moves + (action,))

    def returns(self) -> tuple[float, float]:
        if len(self.moves) < 3:
            return (0.0, 0.0)
        a, b, c = self.moves
        v = float(PAYOFF[4 * a + 2 * b + c])
        return (v, -v)

    def observation(self, player: int) -> np.ndarray:
        return np.array([len(self.moves) / 3] + list(self.moves) + [0.5] * (3 - len(self.moves)), np.float32)

    def key(self) -> tuple[int, ...]:
        return self.moves

    def action_to_string(self, action: int) -> str:
        return str(action)

    def parse_move(self, text: str) -> list[int]:
        raise NotationError("no notation")

    def __str__(self) -> str:
        return f"moves {self.moves}"


G3 = ThreeMove()


def exact_q(state: State) -> dict[int, float]:
    """Q*(s, a) for the mover by brute force (payoffs only at the end)."""

    def value(s: State, player: int) -> float:  # the game's value for `player`
        if s.is_terminal():
            return s.returns()[player]
        vals = [value(s.apply(a), s.current_player) for a in s.legal_actions()]
        best = max(vals)
        return best if s.current_player == player else -best

    return {a: value(state.apply(a), state.current_player) for a in state.legal_actions()}


class TableQ:
    """A Q function from a table by observation (ILLEGAL_Q on the never-legal action 2)."""

    ILLEGAL_Q = 50.0

    def __init__(self, table: dict[bytes, dict[int, float]]):
        self.table = table

    def __call__(self, obs: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        out = torch.full((len(obs), 3), self.ILLEGAL_Q)
        for i, o in enumerate(obs.numpy()):
            for a, v in self.table.get(o.tobytes(), {}).items():
                out[i, a] = v
        return out


def all_states(game: Game) -> list[State]:
    out, stack = [], [game.initial_state()]
    while stack:
        s = stack.pop()
        if not s.is_terminal():
            out.append(s)
            stack.extend(s.apply(a) for a in s.legal_actions())
    return out


def trajectory(moves: tuple[int, int, int]) -> Trajectory:
    s, t = G3.initial_state(), Trajectory()
    for a in moves:
        obs, mask = encode([s])
        t.obs.append(obs[0])
        t.mask.append(mask[0])
        t.action.append(a)
        t.player.append(s.current_player)
        s = s.apply(a)
    t.returns = s.returns()
    return t


def test_masked_max_and_argmax_never_pick_an_illegal_action():
    rng = np.random.default_rng(0)
    for _ in range(200):
        values = torch.tensor(rng.normal(size=(8, 9)) * 10)
        mask = torch.tensor(rng.random((8, 9)) < 0.4)
        mask[0] = False  # a terminal row: no legal action
        values[~mask] += 1000.0  # illegal actions look best
        best, top = masked_argmax(values, mask), masked_max(values, mask)
        assert best[0] == -1 and top[0] == 0
        for i in range(1, 8):
            if mask[i].any():
                assert mask[i, best[i]]
                assert top[i] == values[i][mask[i]].max()


def test_the_agent_and_self_play_never_choose_an_illegal_action(tmp_path):
    net = make_qnet(TTT, [16], dueling=True, seed=0)
    with torch.no_grad():
        net.mlp.head.bias[4] = 100.0  # the centre looks best everywhere, also when it is taken
    cfg = DQNConfig(hidden=[16])
    path = checkpoints.save(tmp_path / "q.pt", kind="dqn", game="tictactoe", model=net.state_dict(),
                            config=cfg.to_dict(), step=0)  # fmt: skip
    agent = make_agent(f"dqn:{path}", TTT, seed=0)
    s = TTT.initial_state().apply(4)  # X took the centre
    assert agent.act(s) in s.legal_actions()
    assert agent.evaluate(s).top[0][0] in s.legal_actions()
    trajs, _ = play_games(TTT, net, 8, 0.0, np.random.default_rng(0))  # greedy self-play
    for t in trajs:
        assert all(m[a] for m, a in zip(t.mask, t.action, strict=True))


def test_nstep_transitions_on_the_three_move_game():
    g = 0.9
    t = trajectory((1, 1, 0))  # p0: a=1, p0: b=1, p1: c=0 -> PAYOFF[6] = 1 for p0
    one = nstep_transitions(t, 1, g)
    assert one.sign.tolist() == [1.0, -1.0, 0.0]  # p0 moves again (+), then p1 moves (-), then the end
    assert one.discount.tolist() == pytest.approx([g, g, 0.0])
    assert one.ret.tolist() == [0.0, 0.0, -1.0]  # the last move's payoff from p1's view
    assert np.array_equal(one.next_obs[0], t.obs[1]) and np.array_equal(one.next_obs[1], t.obs[2])
    two = nstep_transitions(t, 2, g)
    assert two.sign.tolist() == [-1.0, 0.0, 0.0] and np.array_equal(two.next_obs[0], t.obs[2])
    assert two.discount.tolist() == pytest.approx([g * g, 0.0, 0.0])
    assert two.ret.tolist() == pytest.approx([0.0, g * 1.0, -1.0])  # p0 at decision 1: γ^(3-1-1) · (+1)
    three = nstep_transitions(t, 3, g)
    assert three.ret.tolist() == pytest.approx([g * g, g, -1.0]) and not three.discount.any()


@pytest.mark.parametrize("double", [False, True])
def test_negamax_targets_reproduce_the_exact_values(double):
    # with Q = Q* (and γ = 1) every 1-step target is Q*(s, a): the backup takes the right player's view
    table = {encode([s])[0][0].tobytes(): exact_q(s) for s in all_states(G3)}
    q = TableQ(table)
    for moves in [(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)]:
        t = trajectory(moves)  # type: ignore[arg-type]
        batch = nstep_transitions(t, 1, 1.0)
        target = td_targets(batch, q, q, double)
        states = [
            G3.initial_state(),
            G3.initial_state().apply(moves[0]),
            G3.initial_state().apply(moves[0]).apply(moves[1]),
        ]
        expected = [exact_q(s)[a] for s, a in zip(states, moves, strict=True)]
        assert target.tolist() == pytest.approx(expected), moves  # never 50: the illegal action 2 is masked
    # by hand: at (1,) p0 takes b = 1 (p1 then can only pick c in {1, 1}: +1); at () a = 1 is worth +1
    assert exact_q(G3.initial_state()) == {0: 0.0, 1: 1.0}


def test_double_q_values_the_online_choice_with_the_target_network():
    t = trajectory((0, 0, 0))
    batch = nstep_transitions(t, 1, 1.0)
    key = t.obs[1].tobytes()
    online = TableQ({key: {0: 1.0, 1: 0.0}})  # online prefers action 0 at decision 1
    target = TableQ({key: {0: 0.25, 1: 0.75}})  # target prefers action 1
    assert float(td_targets(batch, online, target, double=True)[0]) == pytest.approx(0.25)
    assert float(td_targets(batch, online, target, double=False)[0]) == pytest.approx(0.75)


def replay_with(priorities: list[float], alpha: float) -> Replay:
    r = Replay(8, 1, 2, prioritized=True, alpha=alpha)
    n = len(priorities)
    r.add(Transitions(np.arange(n, dtype=np.float32)[:, None], np.ones((n, 2), bool), np.zeros(n, np.int64),
                      np.zeros(n, np.float32), np.zeros((n, 1), np.float32), np.ones((n, 2), bool),
                      np.ones(n, np.float32), np.ones(n, np.float32)))  # fmt: skip
    r.update_priorities(np.arange(n), np.array(priorities) - 0.01, eps=0.01)  # |δ| + eps = the given values
    return r


def test_prioritized_replay_probabilities_frequencies_and_weights():
    alpha, beta = 0.5, 0.4
    r = replay_with([1.0, 4.0, 9.0, 16.0], alpha)  # p = (|δ| + eps)^α = 1, 2, 3, 4
    assert r.probabilities() == pytest.approx([0.1, 0.2, 0.3, 0.4])
    sample = r.sample(200_000, np.random.default_rng(1), beta)
    freq = np.bincount(sample.index, minlength=4) / len(sample.index)
    assert freq == pytest.approx([0.1, 0.2, 0.3, 0.4], abs=0.005)
    # w_i = (N P_i)^-β / max_j (N P_j)^-β, the max at the least likely transition (P = 0.1)
    expected = [(4 * p) ** -beta / (4 * 0.1) ** -beta for p in (0.1, 0.2, 0.3, 0.4)]
    assert r.weights(np.arange(4), beta) == pytest.approx(expected)
    assert expected[0] == 1.0 and r.weights(np.arange(4), 1.0)[3] == pytest.approx(0.25)
    # a new transition comes in at the largest priority so far, so it is sampled soon
    r.add(Transitions(np.ones((1, 1), np.float32), np.ones((1, 2), bool), np.zeros(1, np.int64), np.zeros(1, np.float32),
                      np.zeros((1, 1), np.float32), np.ones((1, 2), bool), np.ones(1, np.float32), np.ones(1, np.float32)))  # fmt: skip
    assert r.probabilities()[4] == pytest.approx(4 / 14)


def test_uniform_replay_has_unit_weights():
    r = replay_with([1.0, 4.0], 0.5)
    r.prioritized = False
    s = r.sample(1000, np.random.default_rng(0), 0.4)
    assert set(s.weight.tolist()) == {1.0} and r.probabilities() == pytest.approx([0.5, 0.5])


def tiny_config(**kw) -> DQNConfig:
    base = dict(games=64, eval_every=32, hidden=[16], min_replay=64, batch_size=32, parallel_games=16,
                target_update=20, epsilon_games=64, lr_end=1e-4, lr_games=48, beta_games=64, eval_games=0, minimax_check=False, n_step=2)  # fmt: skip
    base.update(kw)
    return DQNConfig(**base)


def test_resume_gives_the_weights_of_an_uninterrupted_run(tmp_path):
    train(tiny_config(), tmp_path / "a")
    train(tiny_config(games=32), tmp_path / "b")
    train(tiny_config(), tmp_path / "b", resume=True)
    a, b = (checkpoints.load(tmp_path / x / "latest.pt", kind="dqn") for x in "ab")
    assert a["step"] == b["step"] == 64
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    for k in a["extra"]["target"]:
        assert torch.equal(a["extra"]["target"][k], b["extra"]["target"][k]), k
    assert torch.equal(a["extra"]["replay"]["priority"], b["extra"]["replay"]["priority"])
    assert a["extra"]["counters"] == b["extra"]["counters"]
    rows = [r["games"] for r in RunFolder(tmp_path / "b").read_metrics()]
    assert rows == [0, 32, 64]
    with pytest.raises(ValueError, match="already holds a run"):
        train(tiny_config(), tmp_path / "a")
    with pytest.raises(ValueError, match="cannot resume: the run has hidden"):
        train(tiny_config(games=96, hidden=[8]), tmp_path / "a", resume=True)


def test_a_fake_evaluate_receives_the_expected_requests(tmp_path):
    requests = []

    def fake(request):
        requests.append(request)
        m = {o.name: MatchSummary(o.name, 1, 1, 0, 1.0) for o in request.opponents}
        return EvalReport(m, {request.step: (10.0 * request.step, 5.0)})

    cfg = tiny_config(eval_games=4, eval_opponents=["random", "minimax"], minimax_check=True)
    last = train(cfg, tmp_path / "run", evaluate=fake)
    assert [r.step for r in requests] == [0, 32, 64]
    for r in requests:
        assert r.candidate == tmp_path / "run" / "checkpoints" / f"iter-{r.step:08d}.pt" and r.candidate.is_file()
        assert [(o.name, o.games, o.spec) for o in r.opponents] == [("random", 4, "random"), ("minimax", 4, "minimax")]
        assert r.seed == (0, r.step, "eval") and r.run == f"dqn:{(tmp_path / 'run').as_posix()}:games-{r.step:08d}"
    assert last["minimax_score"] == 0.75 and last["random_wdl"] == [1, 1, 0] and last["elo"] == 640.0
    assert 0.0 < last["argmax_optimal"] <= 1.0 and last["positions"] == 4520
    assert checkpoints.load(tmp_path / "run" / "best.pt", kind="dqn")["step"] in (0, 32, 64)


def test_epsilon_and_beta_schedules():
    cfg = DQNConfig(epsilon_start=1.0, epsilon_end=0.1, epsilon_games=100, priority_beta=0.4, beta_games=200)
    assert [cfg.epsilon_at(g) for g in (0, 50, 100, 1000)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    assert [cfg.beta_at(g) for g in (0, 100, 200, 999)] == pytest.approx([0.4, 0.7, 1.0, 1.0])
    cfg = DQNConfig(lr=1e-3, lr_end=1e-4, lr_games=100)
    assert [cfg.lr_at(g) for g in (0, 50, 100, 200)] == pytest.approx([1e-3, 5.5e-4, 1e-4, 1e-4])


def test_cli_trains_resumes_and_the_agent_plays(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "dqn", "--game", "tictactoe", "--out", str(out), "--games", "32", "--eval-every", "16",
            "--hidden", "16", "--min-replay", "32", "--set", "eval_games=2", "--set", 'eval_opponents=["random"]',
            "--no-progress"]  # fmt: skip
    assert main(args) == 0
    assert {"config.toml", "metrics.jsonl", "latest.pt", "best.pt", "arena.sqlite", "elo.png"} <= {
        p.name for p in out.iterdir()
    }
    assert main(["train", "dqn", "--out", str(out), "--games", "48", "--resume", "--no-progress"]) == 0
    assert checkpoints.load(out / "latest.pt", kind="dqn")["step"] == 48
    assert main(["train", "dqn", "--out", str(out), "--no-progress"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    agent = make_agent(f"dqn:{out / 'best.pt'}", TTT, seed=0)
    s = TTT.initial_state()
    while not s.is_terminal():
        s = s.apply(agent.act(s))
    assert math.isfinite(agent.evaluate(TTT.initial_state()).value)


def test_the_committed_network_plays_a_minimax_optimal_move_in_95_percent_of_positions():
    from pathlib import Path

    from training.deeprl import greedy_actions, optimal_fraction
    from training.dqn import load_qnet

    net = load_qnet(Path(__file__).resolve().parents[3] / "models" / "dqn-tictactoe.pt", TTT)
    fraction, positions = optimal_fraction(TTT, lambda states: greedy_actions(net, states))
    assert positions == 4520 and fraction >= 0.95
