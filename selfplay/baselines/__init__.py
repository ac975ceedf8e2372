"""The baseline agents that learn nothing: `alphabeta`, `mcts`, `pubeval` and `gnubg` (registered in selfplay/registry.py).

alphabeta.py (negamax alpha-beta), mcts.py (UCT with random rollouts), pubeval.py (Tesauro's
linear backgammon evaluator; its weights in data/pubeval_weights.tsv) and gnubg.py (GNU
Backgammon as an opponent and an oracle, driven through gnubg_script.py inside gnubg).
"""
