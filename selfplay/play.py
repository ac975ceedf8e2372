"""Play any game against any agent in the terminal: `selfplay play`.

The session knows no rules: it draws `state.render(...)`, reads moves with
`state.parse_move(...)` (a whole turn or its beginning), lists `games.turns(...)`, and writes
records with `game.record_text(...)`. Everything a game shows or accepts comes from its module.
"""

from __future__ import annotations

import os
import random
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import games
from games import IllegalActionError, NotationError, State
from games.agent import Evaluation, is_cube_decision
from games.base import sample_outcome
from games.spec import GameSpec
from selfplay.agents import Agent, AgentSpecError, make_agent
from selfplay.analysis import GameRecord, format_text
from selfplay.analysis.runner import analyse_record
from training.run import atomic_write

# The strongest shipped agents per game, best first; the first one that can be made is the default.
DEFAULT_OPPONENTS: dict[str, tuple[str, ...]] = {
    "tictactoe": ("minimax",),
    "checkers": ("alphabeta:depth=6",),
    "backgammon": ("td:builtin", "gnubg:ply=0", "pubeval"),
}

HELP = """commands:
  <move>      a move in the game's notation (a whole turn, or its first part)
              with the doubling cube, before rolling: roll or double; when doubled: take or drop (beaver)
  moves       list the legal moves
  hint        the agent's suggestion, with its evaluation
  undo        take back the last full turn of each side
  save FILE   write the game so far to FILE
  (after the game: analyze, to score every move with a strong agent)
  resign      give up this game; backgammon: resign [single|gammon|backgammon], the points
              it gives stated before you confirm (in a match the score moves on, the next game begins)
  resign match  concede the whole match
  quit        leave (also Ctrl-D / Ctrl-C)
  help        this text"""


def help_text(game: games.Game) -> str:
    """HELP for `game`: no cube commands without the doubling cube, no match or backgammon resignations where
    there are none (tic-tac-toe's help is the commands tic-tac-toe takes)."""
    match = game.cube is not None and game.cube.match_length > 0
    lines = []
    for line in HELP.splitlines():
        if game.cube is None and "doubling cube" in line:
            continue
        if line.startswith("  resign match") and not match:
            continue
        if line.startswith("  resign ") and not game.resign_kinds:  # resigning just loses: no kinds, no points
            lines.append("  resign      give up this game")
            continue
        if lines and lines[-1] == "  resign      give up this game" and line.startswith(" " * 14):
            continue  # the backgammon details of resign
        if not match:
            line = line.replace(" (in a match the score moves on, the next game begins)", "")
        lines.append(line)
    return "\n".join(lines)


class Quit(Exception):
    """The user left (quit, end of input or Ctrl-C)."""


class Resign(Exception):
    """The player to move resigned."""


def use_color(stream: IO[str], no_color_flag: bool) -> bool:
    """ANSI colour only on a terminal, and never with --no-color or NO_COLOR set."""
    if no_color_flag or os.environ.get("NO_COLOR"):
        return False
    return bool(getattr(stream, "isatty", lambda: False)()) and os.environ.get("TERM") != "dumb"


@dataclass
class Seat:
    """Who plays one side: a human (agent None) or an agent."""

    name: str
    agent: Agent | None = None

    @property
    def human(self) -> bool:
        """Whether a person types this side's moves."""
        return self.agent is None


@dataclass
class PlaySession:
    """One or more games between two seats, on a text terminal."""

    game: games.Game
    seats: list[Seat]
    stdin: IO[str] = field(default_factory=lambda: sys.stdin)
    stdout: IO[str] = field(default_factory=lambda: sys.stdout)
    seed: int | None = None
    color: bool = False
    manual_dice: bool = False
    start: State | None = None
    delay: float = 0.0
    hint_agent: Agent | None = None
    hint_spec: str | None = None  # the spec the hint agent is made from, at the first hint (unless hint_agent is given)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.session_points = [0.0, 0.0]  # money play: each seat's net points over the session's games
        self.games_played = 0
        self.resigner: int | None = None  # the player who resigned the game just played
        self.resign_points = 0  # backgammon: the points that resignation gave the opponent
        # A match's games before its last resigned game: (start, steps, result tags) each. No step joins a
        # resigned game to the next (`Game.resign_game`), so the record holds the match in these pieces.
        self.pieces: list[tuple[State, list[int], dict[str, str]]] = []

    # --- terminal ---------------------------------------------------------------------------

    def say(self, text: str = "") -> None:
        """Print a line (or several)."""
        self.stdout.write(text + "\n")
        self.stdout.flush()

    def ask(self, prompt: str) -> str:
        """Read one line; Quit on end of input."""
        self.stdout.write(self._bold(prompt))
        self.stdout.flush()
        line = self.stdin.readline()
        if not line:
            self.say()
            raise Quit
        return line.strip()

    def _bold(self, text: str) -> str:
        return f"\x1b[1m{text}\x1b[0m" if self.color else text

    def _dim(self, text: str) -> str:
        return f"\x1b[2m{text}\x1b[0m" if self.color else text

    # --- the game loop ----------------------------------------------------------------------

    def run(self) -> int:
        """Play until the user does not want another game; 0 on a normal exit."""
        try:
            while True:
                self.play_one()
                self.tally_money_game()
                if all(not s.human for s in self.seats):
                    return 0
                if self.ask("play again? [y/N] ").lower() not in ("y", "yes"):
                    self.say("goodbye")
                    return 0
        except (Quit, KeyboardInterrupt):
            self.say("goodbye")
            return 0

    def play_one(self) -> State:
        """One game from the start position; returns the final state."""
        self.state = self.start if self.start is not None else self.game.initial_state()
        self.first_state = self.state
        self.steps: list[int] = []  # every step from first_state, chance outcomes included
        self.chance_at: list[int] = []  # the index in self.steps of each chance outcome
        # Every outcome rolled in this game, in order: undo keeps them, so the same chance node comes out the
        # same after a take-back (as in gnubg) — a seeded game replays and no one can fish for a better roll.
        self.rolled: list[int] = []
        self.last_turn: tuple[int, ...] = ()
        self.last_from: State | None = None  # the position last_turn was played from (the board names its hits)
        self.turn_starts: list[int] = []  # len(self.steps) when each human turn began
        self.result_note = ""
        self.resigner = None
        self.resign_points = 0
        self.pieces = []
        self.board_fresh = False
        self.game_start = 0  # len(self.steps) where the current game of a match began
        try:
            while not self.state.is_terminal():
                if self.state.is_chance():
                    self.chance_step()
                elif self.seats[self.state.current_player].human:
                    self.human_turn()
                else:
                    self.agent_turn()
        except Resign:
            pass
        self.show_board()
        self.say(self._bold(f"game over: {self.result_note or self.describe_result()}"))
        if any(s.human for s in self.seats):
            self.after_game()
        return self.state

    def after_game(self) -> None:
        """Offer to save (a name is read only when asked for) or analyse the game; Quit on 'quit'."""
        while True:
            answer = self.ask("save this game? [y/N, analyze, quit] ")
            word, _, rest = answer.partition(" ")
            word = word.lower()
            if word in ("analyze", "analyse") and not rest:
                self.analyze()
            elif word == "quit" and not rest:
                raise Quit
            elif word in ("", "n", "no") and not rest:
                return
            elif word == "save" and rest.strip():  # the command typed in full: save FILE
                if self.save(rest.strip()):
                    return
            elif word in ("y", "yes") and not rest:
                name = self.ask("file name (Enter: do not save): ")
                if not name or self.save(name):
                    return
            else:
                self.say(f"answer y or n (or Enter: no), analyze, or quit; not {answer!r}")

    def tally_money_game(self) -> None:
        """Money play: add the game's points to the session's and print the running score ('session after 2 games:
        X (you) +3, O (pubeval) -3'); a resignation costs the resigner the cube's value (a single game)."""
        rules = self.game.cube
        if rules is None or rules.kind != "money":
            return
        cube = self.state.cube
        if self.state.is_terminal():
            won = self.state.returns()
        elif self.resigner is not None and cube is not None:
            points = float(self.resign_points or cube.value)  # what the resignation conceded (`resign`)
            won = tuple(points * (1 if p != self.resigner else -1) for p in (0, 1))
        else:
            return  # left mid-game: the game does not count
        self.games_played += 1
        for p in (0, 1):
            self.session_points[p] += won[p]
        shown = ", ".join(f"{s.name} {self.session_points[p] + 0:+g}" for p, s in enumerate(self.seats))
        self.say(f"session after {self.games_played} game{'s' if self.games_played != 1 else ''}: {shown}")

    def analyze(self) -> None:
        """Analyse the game played (every move scored by the game's default analysis agent) and print the report;
        a match with resigned games, piece by piece (`pieces`)."""

        names = (self.seats[0].name, self.seats[1].name)
        pieces = [*self.pieces, (self.first_state, list(self.steps), self.resignation_tags())]
        for k, (start, steps, tags) in enumerate(pieces, 1):
            label = "this game" if len(pieces) == 1 else f"this match, part {k} of {len(pieces)}"
            if not steps and len(pieces) > 1:
                continue  # a match's game resigned before a move, or the opening after it: nothing to score
            record = GameRecord(self.game, start, list(steps), tags, label, names)
            what = "the game" if len(pieces) == 1 else label
            self.say(f"analysing {what} ...")
            try:
                report = format_text(analyse_record(record, progress=False))
            except (ValueError, OSError, RuntimeError) as e:
                self.say(f"could not analyse {what}: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
                return
            self.say(report.rstrip())

    def describe_result(self) -> str:
        """'X (minimax) wins' or 'draw', with the game's own words when they add something."""
        r = self.state.returns()
        who = "draw" if r[0] == r[1] else f"{self.seats[0 if r[0] > r[1] else 1].name} wins"
        detail = self.state.result_text()
        for plain in sorted({"draw", *(f"{n} wins" for n in self.game.player_names)}, key=len, reverse=True):
            if not detail.startswith(plain):
                continue
            rest = detail[len(plain) :].strip()  # keep only what the game adds, e.g. '(White has no move)'
            if not rest.startswith("(") or ")" not in rest:
                return f"{who} ({rest})" if rest else who
            close = rest.index(")")
            inner, tail = rest[1:close], rest[close + 1 :].lstrip(" ;")
            if not tail:
                return f"{who} ({inner})"
            # '(gammon, cube 2, 4 points); X wins the match 3-0' -> '(gammon, cube 2, 4 points) and the match 3-0'
            return (
                f"{who} ({inner}) and {tail[len(plain) :].strip()}"
                if tail.startswith(plain)
                else f"{who} ({inner}); {tail}"
            )
        return f"{who} ({detail})" if detail else who

    def step(self, action: int) -> None:
        """Apply one action or outcome and remember it; announce a game of a match that ends with it."""
        before = self.state
        self.state = self.state.apply(action)
        self.steps.append(action)
        self.board_fresh = False
        if not self.state.is_terminal() and _game_number(self.state) != _game_number(before):
            self.game_start = len(self.steps)  # the last play belongs to the game that ended: not marked
            self.announce_game(self.state)

    def announce_game(self, state: State) -> None:
        """A match's game is over (`state` is the next game's opening): who won how many points, the score."""
        cube = state.cube
        assert cube is not None  # a new game of a match: a game with the cube
        result = cube.game_result
        names = [s.name for s in self.seats]
        if result is not None:
            pts = f"{result.points} point{'s' if result.points != 1 else ''}"
            how = "the opponent dropped" if result.kind == "drop" else result.kind
            self.say(self._bold(f"game {cube.game_number} over: {names[result.winner]} wins {pts} ({how})"))
        score = cube.score
        crawford = " — the Crawford game (no doubling)" if cube.crawford else ""
        self.say(f"match to {cube.match_length}: {names[0]} {score[0]}, {names[1]} {score[1]}; "
                 f"game {cube.game_number + 1} begins{crawford}")  # fmt: skip

    def chance_step(self) -> None:
        """Roll (or, with --manual-dice, ask for) the chance outcome."""
        outcomes = [o for o, _ in self.state.chance_outcomes()]
        if self.manual_dice:
            while True:
                text = self.ask("dice (e.g. 5 3)> ")
                outcome = match_outcome(self.state, outcomes, text)
                if outcome is not None:
                    break
                if no_double_here(self.state, outcomes, text):
                    self.say(f"{text!r} is a double, and the opening roll cannot be one (equal dice are rolled "
                             "again): type two different dice, e.g. '5 3'")  # fmt: skip
                    continue
                shown = ", ".join(self.state.action_to_string(o) for o in outcomes[:6])
                self.say(f"cannot read dice {text!r}: type the two dice, e.g. '5 3' (outcomes look like {shown}, ...)")
        else:
            k = len(self.chance_at)
            if k < len(self.rolled) and self.rolled[k] in outcomes:
                outcome = self.rolled[k]  # rolled before a take-back: the same dice again
            else:
                outcome = sample_outcome(self.state, self.rng)
                self.rolled[k:] = [outcome]  # a new path from here (or the first time): forget later rolls
        self.say(self._dim(f"roll: {self.state.action_to_string(outcome)}"))
        self.chance_at.append(len(self.steps))
        self.step(outcome)

    def show_board(self) -> None:
        """Redraw the board from the human's side (or player 0's), last move marked."""
        humans = [p for p, s in enumerate(self.seats) if s.human]
        mover = self.state.current_player
        viewer = mover if mover in humans else (humans[0] if humans else 0)
        self.say()
        self.say(self.state.render(viewer=viewer, color=self.color, last=self.last_turn, before=self.last_from))
        self.board_fresh = True

    def agent_turn(self) -> None:
        """The agent plays its whole turn; print the move and its evaluation."""
        player = self.state.current_player
        seat = self.seats[player]
        assert seat.agent is not None
        if self.delay:
            time.sleep(self.delay)
        turn_start = self.state
        # One decision, one search: the evaluation shown is the one that chose the move.
        first, info = seat.agent.act_with_info(turn_start)
        if is_cube_decision(turn_start):  # one word, and no board: nothing moved
            a = first
            self.step(a)
            shown = cube_equities_text(info)
            self.say(self._bold(f"{seat.name}: {turn_start.action_to_string(a)}") + (f"  ({shown})" if shown else ""))
            return
        evaluation = describe_evaluation(info, turn_start)
        actions: list[int] = [first]
        begun = len(self.steps)
        self.step(first)
        while not self.state.is_terminal() and self.state.current_player == player:
            a = seat.agent.act(self.state)
            actions.append(a)
            self.step(a)
        self.last_turn = tuple(actions) if self.game_start <= begun else ()
        self.last_from = turn_start
        # Once per turn: the human's next turn (after the roll) or the end of the game draws the board, with this
        # play marked; only between two agents is it drawn here.
        if self.state.is_terminal() or any(s.human for s in self.seats):
            self.say(self._bold(f"{seat.name} plays {turn_start.turn_to_string(actions)}") + evaluation)
            return
        self.show_board()
        self.say(self._bold(f"{seat.name} plays {turn_start.turn_to_string(actions)}") + evaluation)

    def human_turn(self) -> None:
        """Read commands and moves until the human's turn is complete."""
        player = self.state.current_player
        seat = self.seats[player]
        turn_start = self.state
        options = games.turns(turn_start)
        if len(options) == 1:  # forced: not a decision, so undo goes back past it
            self.show_board()
            self.say(
                f"{seat.name}: only one legal move, played for you: {turn_start.turn_to_string(options[0].actions)}"
            )
            for a in options[0].actions:
                self.step(a)
            self.last_turn = options[0].actions
            self.last_from = turn_start
            return
        self.turn_starts.append(len(self.steps))
        if not self.board_fresh:
            self.show_board()
        while self.state.current_player == player and not self.state.is_terminal():
            partial = len(self.steps) - self.turn_starts[-1]
            prompt = f"{seat.name} to move" + (" (continue)" if partial else "") + "> "
            if is_cube_decision(self.state):  # the words the cube decision takes
                words = " or ".join(self.state.action_to_string(a) for a in self.state.legal_actions())
                prompt = f"{seat.name}: {words}> "
            line = self.ask(prompt)
            if not line:
                continue
            word, _, rest = line.partition(" ")
            word = word.lower()
            if word == "help":
                self.say(help_text(self.game))
            elif word == "quit":
                raise Quit
            elif word == "resign":
                if self.resign(player, rest.strip().lower()):
                    raise Resign
            elif word == "moves":
                self.list_moves()
            elif word == "hint":
                self.hint()
            elif word == "undo":
                if self.undo():
                    return
            elif word == "save":
                if not rest.strip():
                    self.say("save needs a file name: save FILE")
                else:
                    self.save(rest.strip())
            else:
                self.try_move(line)
        started = self.turn_starts[-1] if self.turn_starts else len(self.steps)
        self.last_turn = tuple(self.steps[started:]) if self.turn_starts and self.game_start <= started else ()
        self.last_from = turn_start

    def resign(self, player: int, kind: str) -> bool:
        """Resign for `player`; True if that ends the play (the game, or a match).

        Backgammon resigns a single game, a gammon or a backgammon (`kind`, default single), its points stated and
        confirmed first; in a match the opponent scores them and the next game begins (`Game.resign_game`), or the
        match ends when they reach its length. `resign match` concedes the whole match.
        """
        seat, other = self.seats[player], self.seats[1 - player]
        self.resign_points = 0
        view = self.state.cube
        match = view is not None and view.match_length > 0
        if kind == "match":
            if not match:
                self.say("resign match is for a match; this is one game: type resign")
                return False
            if self.ask(f"resign the match: {other.name} wins it. resign? [y/N] ").lower() not in ("y", "yes"):
                self.say("not resigned; the match goes on")
                return False
            self.result_note = f"{seat.name} resigns the match; {other.name} wins"
            self.resigner = player
            return True
        if not self.game.resign_kinds:  # resigning just loses the game
            self.result_note = f"{seat.name} resigns; {other.name} wins"
            self.resigner = player
            return True
        kind = kind or "single"
        try:
            points = self.game.resign_points(self.state, kind)
            after = self.game.resign_game(self.state, player, points)  # in a match: the next game, or the end
        except ValueError:
            more = ", resign match" if match else ""
            self.say(f"cannot resign {kind!r}: type resign (a single game), resign gammon or resign backgammon{more}")
            return False
        pts = f"{points} point{'s' if points != 1 else ''}"
        at = f" with the cube at {view.value}" if view is not None and view.value > 1 else ""
        conceded = {"single": "a single game", "gammon": "a gammon", "backgammon": "a backgammon"}[kind]
        won = f"{other.name} wins {pts}"
        if after is not None and after.is_terminal():  # the points reach the match length
            score = after.cube.score if after.cube is not None else (0, 0)
            won += f" and the match {score[1 - player]}-{score[player]}"
        answer = self.ask(f"resign {conceded}{at}: {won}. resign? [y/N] ").lower()
        if answer not in ("y", "yes"):
            self.say("not resigned; the game goes on")
            return False
        note = f"{seat.name} resigns {conceded}; {won}"
        if after is not None and not after.is_terminal():
            self.next_game_after_resignation(after, self.game.resignation_tags(self.state, player, note), note)
            return False  # the match goes on: the next game's opening roll
        self.resign_points = points
        self.result_note = note
        self.resigner = player
        return True

    def next_game_after_resignation(self, opening: State, tags: dict[str, str], note: str) -> None:
        """Go on with the match at `opening` (`Game.resign_game`): the resigned game becomes a piece of the record,
        the next game starts afresh (no undo past a resignation), and the score is announced."""
        self.pieces.append((self.first_state, list(self.steps), tags))
        self.state = self.first_state = opening
        self.steps, self.chance_at, self.rolled, self.turn_starts = [], [], [], []
        self.last_turn, self.last_from = (), None
        self.game_start = 0
        self.board_fresh = False
        cube = opening.cube
        assert cube is not None  # a match's game: a game with the cube
        names = [s.name for s in self.seats]
        crawford = " — the Crawford game (no doubling)" if cube.crawford else ""
        self.say(self._bold(f"{note}; match to {cube.match_length}: {names[0]} {cube.score[0]}, {names[1]} "
                            f"{cube.score[1]}; game {cube.game_number + 1} begins{crawford}"))  # fmt: skip

    def resignation_tags(self) -> dict[str, str]:
        """The record tags of the game's result when it ended by resignation (`Game.resignation_tags`), else none."""
        if self.resigner is None or self.state.is_terminal():
            return {}
        return self.game.resignation_tags(self.state, self.resigner, self.result_note)

    def try_move(self, text: str) -> None:
        """Parse and apply move text; a one-line reason and no change if it is not legal."""
        try:
            actions = self.state.parse_move(text)
        except (NotationError, IllegalActionError) as e:
            # "12-16 is not a move: 16 is occupied" -> "16 is occupied": the person has just typed 12-16
            reason = str(e).splitlines()[0].removeprefix(f"{text.strip()} is not a move: ")
            self.say(f"not a legal move: {reason}{self.moves_like(text)}")
            return
        before = (self.state, len(self.steps))
        try:
            for a in actions:
                self.step(a)
        except IllegalActionError as e:  # the parser accepted a sequence that the rules do not
            self.state, n = before
            del self.steps[n:]
            self.say(f"not a legal move: {str(e).splitlines()[0]}")
            return
        if not self.state.is_terminal() and self.state.current_player == before[0].current_player:
            self.show_board()
            self.say(f"played {before[0].turn_to_string(actions)}; the turn goes on")

    def moves_like(self, text: str) -> str:
        """'; legal moves from 11: 11-15, 11-16' for text starting on a square with legal moves, else a pointer."""
        start = re.split(r"[-x/\s*]", text.strip().lower(), maxsplit=1)[0]
        if start:
            options = self.move_texts()
            same = [o for o in options if re.split(r"[-x/\s*]", o.lower(), maxsplit=1)[0] == start]
            if same:
                return f"; legal moves from {start}: {', '.join(same)}"
        return "  (type 'moves' for the list, 'help' for commands)"

    def move_texts(self) -> list[str]:
        """Every legal complete move from here, in notation (one per distinct result)."""
        return [self.state.turn_to_string(t.actions) for t in games.turns(self.state, distinct=True)]

    def list_moves(self) -> None:
        """Every legal complete move from here, in notation."""
        options = self.move_texts()
        self.say(f"{len(options)} legal moves: " + ", ".join(options))

    def hint(self) -> None:
        """The hint agent's suggestion: its ranked complete moves where it ranks them, else its move (nothing is played)."""
        agent = self.hinter()
        if agent is None:
            self.say("no agent to ask for a hint in a game between two humans (give one with --hint-agent SPEC)")
            return
        first, info = agent.act_with_info(self.state)  # one search: the move and what it was chosen by
        if is_cube_decision(self.state):
            self.cube_hint(agent, info, first)
            return
        if info is not None and info.turns:
            ranked: dict[str, tuple[float, str]] = {}
            plies = info.turn_plies or (None,) * len(info.turns)
            for (actions, score), ply in zip(info.turns, plies, strict=True):  # best first; one line per move text
                ranked.setdefault(self.state.turn_to_string(actions), (score, "" if ply is None else f"  {ply}-ply"))
            self.say(f"hint ({info.unit}, best first):")
            for i, (text, (score, depth)) in enumerate(list(ranked.items())[:HINT_MOVES], 1):
                self.say(f"  {i}. {text:<24} {score:+.3f}{depth}")
            return
        state, actions = self.state.apply(first), [first]
        while not state.is_terminal() and state.current_player == self.state.current_player:
            a = agent.act(state)
            actions.append(a)
            state = state.apply(a)
        self.say(f"hint: {self.state.turn_to_string(actions)}{describe_evaluation(info, self.state)}")

    def hinter(self) -> Agent | None:
        """The agent that gives hints: its own instance (--hint-agent, else the opponent's spec made afresh), so
        a hint never draws on the opponent's random stream, search tree or planned turn; made at the first hint."""
        if self.hint_agent is None and self.hint_spec is not None:
            self.hint_agent = make_agent(self.hint_spec, self.game, seed=None if self.seed is None else self.seed + 2)
        return self.hint_agent

    def cube_hint(self, agent: Agent, info: Evaluation | None, action: int) -> None:
        """The hint at a cube decision: the agent's cube equities and proper action, else its choice."""
        cube = info.cube if info is not None else None
        if cube:
            units = info.cube_units or "equity"
            unit = {"points": "points, cubeful", "mwc": "match-winning chance"}.get(units, units)
            self.say(f"hint ({unit}, from the doubler's side):")
            for key, value in cube.items():
                shown = f"{100 * value:.1f}%" if units == "mwc" else f"{value:+.3f}"
                self.say(f"  {key:<16} {shown}")
            decision = info.cube_decision
            if decision:
                self.say(f"  proper cube action: {decision}")
            self.say(f"  {agent.spec or agent.name} plays: {self.state.action_to_string(action)}")
            return
        word = self.state.action_to_string(action)
        self.say(f"hint: {word} ({agent.spec or agent.name} gives no cube equities)")

    def undo(self) -> bool:
        """Take back this turn's moves, or else the human's last decision and everything after it; True if taken back.

        Forced turns (one legal move, played for the human) are not decisions: undo goes back past
        them, and past the opponent's moves, to the start of the human's previous turn with a choice,
        so the turn loop starts that turn again.
        """
        current = self.turn_starts[-1]
        if len(self.steps) > current:
            target = current  # moves already made this turn
        elif len(self.turn_starts) >= 2:
            target = self.turn_starts[-2]  # the previous human turn, and everything since
        else:
            self.say("nothing to undo")
            return False
        state = self.first_state
        for a in self.steps[:target]:
            state = state.apply(a)
        self.state = state
        del self.steps[target:]
        self.chance_at = [i for i in self.chance_at if i < target]  # self.rolled keeps the dice taken back
        self.turn_starts = [t for t in self.turn_starts if t < target]  # human_turn appends it again
        self.last_turn = ()
        self.board_fresh = False
        self.say("taken back")
        return True

    def save(self, name: str) -> bool:
        """Write the game record atomically, asking before replacing a file; a one-line message if it cannot be
        written. True when saved."""
        tags = {"Event": "selfplay play", "Date": time.strftime("%Y.%m.%d")}
        for p, seat in enumerate(self.seats):
            tags[self.game.player_names[p].capitalize() if p < 2 else f"player {p}"] = seat.name
        pieces = [*self.pieces, (self.first_state, self.steps, self.resignation_tags())]  # a resigned game's result
        path = Path(name)
        if path.is_dir():
            self.say(f"could not save to {name}: it is a folder; give a file name such as {path / 'game.txt'}")
            return False
        if path.exists():
            while (answer := self.ask(f"{name} exists; replace it? [y/N] ").lower()) not in ("", "y", "yes", "n", "no"):
                self.say(f"answer y or n (Enter: no), not {answer!r}")
            if answer not in ("y", "yes"):
                self.say(f"not saved: {name} is kept as it was")
                return False
        try:
            atomic_write(path, self.game.record_pieces_text(pieces, tags))
        except OSError as e:
            self.say(f"could not save to {name}: {e.strerror or e}")
            return False
        self.say(f"saved to {name}")
        return True


def match_outcome(state: State, outcomes: Sequence[int], text: str) -> int | None:
    """The chance outcome `text` names, read as gnubg reads dice.

    Labelled dice ('X3 O1', 'o1 x3') must match the outcome's labelled dice. Bare digits are
    read in order, the first die to the player shown first ('3 1' at the opening: X3 O1); where
    the order does not matter (an ordinary roll, written higher first) any order is accepted,
    but only when it names one outcome.
    """
    labelled = sorted((m.group(1).lower(), m.group(2)) for m in re.finditer(r"([A-Za-z])\s*([0-9])", text))
    digits = [ch for ch in text if ch.isdigit()]
    if not digits:
        return None
    notation = {o: state.action_to_string(o) for o in outcomes}
    if labelled and len(labelled) == len(digits):
        for o, name in notation.items():
            if sorted((m.group(1).lower(), m.group(2)) for m in re.finditer(r"([A-Za-z])([0-9])", name)) == labelled:
                return o
        return None
    in_order = [o for o, name in notation.items() if [ch for ch in name if ch.isdigit()] == digits]
    if in_order:
        return in_order[0]
    any_order = [o for o, name in notation.items() if sorted(ch for ch in name if ch.isdigit()) == sorted(digits)]
    return any_order[0] if len(any_order) == 1 else None


def no_double_here(state: State, outcomes: Sequence[int], text: str) -> bool:
    """Whether `text` names a double (two equal dice) where no outcome is one: backgammon's opening roll."""
    digits = [ch for ch in text if ch.isdigit()]
    if len(digits) != 2 or digits[0] != digits[1] or digits[0] not in "123456":
        return False
    names = (state.action_to_string(o) for o in outcomes)
    return not any(len(d := [ch for ch in name if ch.isdigit()]) == 2 and d[0] == d[1] for name in names)


HINT_MOVES = 8  # complete moves a hint lists, as gnubg's hint shows a handful


def describe_evaluation(info: Evaluation | None, state: State) -> str:
    """'  (value +0.42; top: a3 0.61, ...)' from an agent's evaluation of `state`, or '' if it says nothing."""
    if info is None:
        return ""
    parts = []
    if info.win_probability is not None:
        parts.append(f"win probability {100 * info.win_probability:.0f}%")
    if info.value is not None:
        parts.append(f"value {info.value + 0.0:+.3f}")
    if info.turns:  # whole plays (backgammon: every checker move of the play), one number format
        ranked: dict[str, float] = {}
        for actions, score in info.turns:
            ranked.setdefault(state.turn_to_string(actions), score)
        parts.append("top: " + ", ".join(f"{text} {score + 0:+.3f}" for text, score in list(ranked.items())[:3]))
    elif info.top:
        parts.append(
            "top: "
            + ", ".join(f"{state.action_to_string(a)} {score_text(score, info.unit)}" for a, score in info.top[:3])
        )
    return f"  ({'; '.join(parts)})" if parts else ""


def score_text(score: float, unit: str) -> str:
    """A ranked move's score in one format per unit: '79 visits', '0.42 prior', '+0.310' (values, equities)."""
    if unit == "visits":
        return f"{round(score)} visits"
    if unit == "prior":
        return f"{score + 0:.2f} prior"
    if unit == "win probability":
        return f"{100 * score:.0f}%"
    return f"{score + 0:+.3f}"


def cube_equities_text(info: Evaluation | None) -> str:
    """'no double 48.7%, double/take 41.8%, double/drop 59.9%' (match-winning chances) or points, from
    an evaluation's cube equities (the doubler's view); '' when it has none."""
    cube = (info.cube if info is not None else None) or {}
    mwc = info is not None and info.cube_units == "mwc"
    return ", ".join(f"{k.replace(', ', '/')} " + (f"{100 * v:.1f}%" if mwc else f"{v:+.3f}") for k, v in cube.items())


def _game_number(state: State) -> int:
    """Which game of a match `state` is in (`state.cube`), from 0; 0 in a game without the cube."""
    return 0 if state.cube is None else state.cube.game_number


def make_opponent(game: games.Game, spec: str | None, seed: int | None) -> Agent:
    """The agent for `spec`, or the strongest shipped agent for the game that can be made."""
    if spec is not None:
        return make_agent(spec, game, seed=seed)
    errors = []
    for candidate in DEFAULT_OPPONENTS.get(game.name, ("random",)):
        try:
            return make_agent(candidate, game, seed=seed)
        except (AgentSpecError, ValueError, OSError, RuntimeError, ImportError) as e:
            errors.append(f"{candidate}: {e}")
    raise ValueError(f"no default opponent for {game.name} could be made ({'; '.join(errors)})")


def build_session(
    game_spec: GameSpec,
    opponent: str | None,
    you: str,
    seed: int | None,
    start_text: str | None,
    watch: Sequence[str] | None,
    delay: float,
    manual_dice: bool,
    color: bool,
    stdin: IO[str],
    stdout: IO[str],
    hint_agent: str | None = None,
) -> PlaySession:
    """A session from the command line's choices (bad choices raise ValueError).

    Hints come from their own agent, never the opponent's instance: `hint_agent`'s spec (made now, so a bad
    spec is refused before play), else the opponent's spec made afresh at the first hint.
    """
    game = game_spec.make()
    start = game.parse_position(start_text) if start_text else None
    if watch:
        if len(watch) != 2:
            raise ValueError("--watch takes two agent specs: --watch A B")
        seats = [
            Seat(f"{game.player_names[i]} ({spec})", make_agent(spec, game, seed=None if seed is None else seed + i))
            for i, spec in enumerate(watch)
        ]
        return PlaySession(game, seats, stdin, stdout, seed, color, manual_dice, start, delay)
    if you not in ("first", "second", "random"):
        raise ValueError(f"--you must be first, second or random, got {you!r}")
    human_player = {"first": 0, "second": 1}.get(you, random.Random(seed).randrange(2))
    names = game.player_names
    hinter = None if hint_agent is None else make_agent(hint_agent, game, seed=None if seed is None else seed + 2)
    if opponent == "human":
        seats = [Seat(f"{names[0]} (human)"), Seat(f"{names[1]} (human)")]
        return PlaySession(game, seats, stdin, stdout, seed, color, manual_dice, start, delay, hinter)
    agent = make_opponent(game, opponent, seed)
    spec = agent.spec or opponent or "agent"
    seats = [Seat(f"{names[0]} (you)"), Seat(f"{names[1]} (you)")]
    seats[1 - human_player] = Seat(f"{names[1 - human_player]} ({spec})", agent)
    session = PlaySession(game, seats, stdin, stdout, seed, color, manual_dice, start, delay)
    session.hint_agent = hinter
    session.hint_spec = hint_agent or agent.spec or None
    return session
