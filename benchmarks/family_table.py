"""Issue 21's comparison of the learner families on one game; the same code as `selfplay bench families`.

python benchmarks/family_table.py --game tictactoe --train all --runs runs/families-tictactoe --games 40
python benchmarks/family_table.py --game checkers --run ppo=runs/ppo-checkers --agent az=az:models/az-checkers.pt,sims=64
"""

import argparse
import sys

from selfplay.bench.families import add_arguments, run

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(run(parser.parse_args()))
