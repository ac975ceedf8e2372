"""The networks: the chance encoder's straight-through one-hot, shapes, and the numpy twin used by search."""

import numpy as np
import pytest
import torch

import games
from training.muzero.config import NetConfig
from training.muzero.net import NumpyModel, chance_code, make_net, obs_size, scale_latent

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def test_the_chance_code_is_one_hot_forward_and_the_softmax_backward():
    logits = torch.tensor([[2.0, 0.5, -1.0], [0.0, 3.0, 1.0]], requires_grad=True)
    code, probs, onehot = chance_code(logits)
    assert code.tolist() == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] and torch.equal(code, onehot)
    weights = torch.tensor([[1.0, 2.0, 3.0], [-1.0, 0.5, 2.0]])
    (code * weights).sum().backward()
    grad_st = logits.grad.clone()
    logits.grad = None
    (torch.softmax(logits, -1) * weights).sum().backward()  # straight-through: the gradient of the probabilities
    assert torch.allclose(grad_st, logits.grad) and grad_st.abs().sum() > 0
    assert torch.allclose(probs.sum(-1), torch.ones(2))


def test_latents_are_scaled_into_the_unit_interval():
    x = scale_latent(torch.tensor([[3.0, -1.0, 1.0]]))
    assert x.tolist() == [[1.0, 0.0, 0.5]]


@pytest.mark.parametrize("name", ["tictactoe", "checkers", "backgammon"])
def test_shapes_and_the_numpy_twin_agree_with_torch(name):
    game = games.make(name)
    cfg = NetConfig(hidden=16, latent=8, codebook_size=5)
    net = make_net(game, cfg, seed=1).eval()
    state = game.initial_state()
    while state.is_chance():
        state = state.apply(state.chance_outcomes()[0][0])
    obs = state.observation(state.current_player).reshape(-1)
    assert obs.shape == (obs_size(game),)
    model = NumpyModel(net)
    lat, policy, value = model.initial(obs)
    after, sigma, q = model.afterstate(lat, 2)
    nxt, reward, switch, policy2, value2 = model.recurrent(after, 3)
    with torch.no_grad():
        s = net.initial(torch.from_numpy(obs)[None])
        logits, v = net.predict(s)
        a = net.afterstate(s, torch.tensor([2]))
        sig_logits, tq = net.afterstate_predict(a)
        s2, r, sw = net.step(a, torch.nn.functional.one_hot(torch.tensor([3]), 5).float())
    assert policy.shape == (game.num_actions,) and sigma.shape == (5,) and lat.shape == (8,)
    assert np.allclose(policy, torch.softmax(logits, -1)[0].numpy(), atol=1e-5)
    assert np.isclose(value, float(v), atol=1e-5) and np.isclose(q, float(tq), atol=1e-5)
    assert np.allclose(sigma, torch.softmax(sig_logits, -1)[0].numpy(), atol=1e-5)
    assert np.allclose(nxt, s2[0].numpy(), atol=1e-5) and np.isclose(reward, float(r), atol=1e-5)
    assert np.isclose(switch, float(torch.sigmoid(sw)), atol=1e-5)
    assert -1 <= value2 <= 1 and np.isclose(policy2.sum(), 1.0)
