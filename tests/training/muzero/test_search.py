"""The search over a hand-built model: it finds the winning action, samples codes by sigma, and flips views."""

import numpy as np

from training.muzero.search import MinMax, Node, SearchParams, backup, run_search, select_code

A, C = 3, 2


class OneStepWin:
    """A hand-built model: action 1 wins at once (reward +1 for the actor, then an absorbing end worth 0); the
    others lead to a position worth +0.5 to the opponent (the mover changes). Latent: (root, after, action, end)."""

    def initial(self, obs):
        return np.array([1.0, 0, 0, 0]), np.full(A, 1 / A), 0.0

    def afterstate(self, state, action):
        if state[3]:  # past the end: absorbing
            return state, np.array([1.0, 0.0]), 0.0
        return np.array([0, 1.0, float(action), 0]), np.array([1.0, 0.0]), (1.0 if action == 1 else -0.5)

    def recurrent(self, afterstate, code):
        if afterstate[3]:
            return afterstate, 0.0, 1.0, np.full(A, 1 / A), 0.0
        if afterstate[2] == 1.0:
            return np.array([0, 0, 0, 1.0]), 1.0, 1.0, np.full(A, 1 / A), 0.0
        return np.array([0, 0, 0, 0.0]), 0.0, 1.0, np.full(A, 1 / A), 0.5


def test_visit_counts_prefer_the_winning_action():
    #   root --a=1--> afterstate --code 0--> reward +1 (the actor's): Q(1) = +1
    #        --a=0,2--> ... --> the opponent to move, worth +0.5 to it: Q = -0.5
    result = run_search(OneStepWin(), np.zeros(4), np.ones(A, dtype=bool), SearchParams(sims=30))
    assert result.best_action() == 1
    assert result.visits[1] > result.visits[0] + result.visits[2]
    assert np.isclose(result.q[1], 1.0) and result.q[0] < 0
    assert result.visits.sum() == 30


def test_the_root_considers_only_legal_actions():
    legal = np.array([True, False, True])
    result = run_search(OneStepWin(), np.zeros(4), legal, SearchParams(sims=12))
    assert result.visits[1] == 0 and result.visits.sum() == 12
    assert np.isclose(result.prior.sum(), 1.0) and result.prior[1] == 0


def test_root_noise_changes_the_priors_only_with_epsilon():
    rng = np.random.default_rng(0)
    noisy = run_search(OneStepWin(), np.zeros(4), np.ones(A, dtype=bool), SearchParams(4, dirichlet_epsilon=0.5), rng)
    assert not np.allclose(noisy.root.priors, 1 / A) and np.allclose(noisy.prior, 1 / A)


def test_chance_codes_are_visited_in_proportion_to_sigma():
    node = Node(np.zeros(1), np.array([0.75, 0.25]), chance=True)
    for _ in range(8):  # pick argmax sigma(c) / (N(c) + 1), then count the visit
        c = select_code(node)
        node.children.setdefault(c, Node(np.zeros(1), np.ones(A) / A, chance=False)).visits += 1
    assert [node.children[c].visits for c in range(C)] == [6, 2]


def test_backup_turns_values_into_each_nodes_view():
    # root (player X) -> afterstate (X acted) -> decision node (Y to move, switch = 1, reward 0.2 for X)
    root = Node(np.zeros(1), np.ones(A) / A, chance=False)
    after = Node(np.zeros(1), np.ones(C) / C, chance=True)
    leaf = Node(np.zeros(1), np.ones(A) / A, chance=False, reward=0.2, sign=-1.0)
    stats = MinMax()
    backup([root, after, leaf], 0.5, stats)  # the leaf is worth +0.5 to Y
    assert leaf.value() == 0.5
    assert np.isclose(after.value(), 0.2 - 0.5) and np.isclose(root.value(), -0.3)
    same_mover = Node(np.zeros(1), np.ones(A) / A, chance=False, reward=0.0, sign=1.0)  # X moves again
    a2 = Node(np.zeros(1), np.ones(C) / C, chance=True)
    backup([a2, same_mover], 0.5, stats)
    assert a2.value() == 0.5
