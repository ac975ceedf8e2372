"""`selfplay play`: play a game against an agent (or a person, or watch two agents) in the terminal."""

from __future__ import annotations

import argparse
import sys

from games.agent import Number
from selfplay.commands.gamearg import add_game_argument
from selfplay.play import build_session, use_color


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `play` sub-command."""
    p = sub.add_parser("play", help="play a game in the terminal against an agent, a person, or watch two agents")
    add_game_argument(
        p, required=True, what="the game (backgammon,cube=money: money play; backgammon,match=7: a match)"
    )
    p.add_argument("--opponent", metavar="SPEC", help="agent spec, or 'human' (default: the strongest shipped agent)")
    p.add_argument("--you", default="first", help="first, second or random (default first)")
    p.add_argument("--seed", type=int, default=None, help="seed for dice and agents")
    p.add_argument(
        "--from", dest="start", metavar="POSITION", help="start from a position (checkers FEN, backgammon Position ID)"
    )
    p.add_argument(
        "--hint-agent", metavar="SPEC", help="the agent that answers 'hint' (default: a fresh copy of the opponent)"
    )
    p.add_argument("--watch", nargs=2, metavar=("A", "B"), help="watch agent A (first) play agent B")
    p.add_argument(
        "--delay",
        type=Number(float, low=0).flag(),
        default=None,
        help="seconds between moves in watch mode (default 0.5)",
    )
    p.add_argument("--manual-dice", action="store_true", help="type the dice yourself (e.g. to replay a real game)")
    p.add_argument("--no-color", action="store_true", help="plain text, no ANSI colours (NO_COLOR is respected too)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the session and play."""
    delay = args.delay if args.delay is not None else (0.5 if args.watch else 0.0)
    if delay < 0:
        raise ValueError("--delay must be >= 0")
    if args.watch and args.opponent is not None:
        raise ValueError("--opponent has no effect with --watch A B (A and B play each other); give one of them")
    if args.watch and args.hint_agent is not None:
        raise ValueError("--hint-agent has no effect with --watch A B: no one is there to ask for a hint")
    session = build_session(
        args.game,
        args.opponent,
        args.you,
        args.seed,
        args.start,
        args.watch,
        delay,
        args.manual_dice,
        use_color(sys.stdout, args.no_color),
        sys.stdin,
        sys.stdout,
        hint_agent=args.hint_agent,
    )
    return session.run()
