"""Stochastic MuZero: a learned model with afterstates and chance codes, planned over by MCTS.

    from training.muzero.config import load_config
    from training.muzero.loop import train_run
    rows = train_run(load_config("configs/muzero-tictactoe.toml"), "runs/mz-ttt")

`selfplay train muzero --game G --out runs/NAME` is the command line; trained models play as
`muzero:runs/NAME/best.pt,sims=50`. See docs/muzero.md. Modules: config, net, search, selfplay,
buffer, loop, agent (imported on use).
"""
