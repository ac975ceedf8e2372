"""One game for the browser (`selfplay serve`): the terminal session's rules behind a request/answer interface.

A `WebSession` drives a `selfplay.play.PlaySession` (built by `build_session`, as `selfplay play` builds it), so
the rules are the terminal's: the server rolls the dice (`chance_step`: seeded, and the dice already rolled stay
rolled after an undo, kept in `rolled`), a turn with one legal move is played for the human, `undo` goes back to
the human's previous decision, agents answer with `agent_turn` (one search: the evaluation shown is the one that
chose the move), resignations cost `game.resign_points`, and records are `game.record_text` with the
resignation's tags. What the terminal would print goes to the session's log. Pure Python: no HTTP here.
"""

from __future__ import annotations

import io
import time
from collections.abc import Hashable
from pathlib import Path
from typing import Any, NamedTuple

import games
from games import State
from games.agent import is_cube_decision
from games.spec import GameSpec
from selfplay.play import HINT_MOVES, PlaySession, build_session, describe_evaluation
from training.run import atomic_write

YOU = ("first", "second", "random")
RESIGN_WORDS = {"single": "a single game", "gammon": "a gammon", "backgammon": "a backgammon"}


class SessionInputError(ValueError):
    """A request the session cannot read or the rules refuse (an illegal move, a bad name): HTTP 400."""


class SessionStateError(ValueError):
    """A request that is well formed but not possible now (not your turn, the game is over): HTTP 409."""


class LogStream(io.TextIOBase):
    """The terminal session's output, kept as lines: what `PlaySession.say` prints becomes the session's log."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []
        self._partial = ""

    def write(self, text: str) -> int:
        """Append `text`; every complete non-blank line joins `lines`."""
        self._partial += text
        *done, self._partial = self._partial.split("\n")
        self.lines += [line.rstrip() for line in done if line.strip()]
        return len(text)


def first_line(error: BaseException) -> str:
    """An exception's message, one line (its type's name when it has none)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def board_view(game: games.Game, state: State) -> dict[str, Any]:
    """The game's `board_view` of `state`; a game that declares none is shown as its text board (kind "text")."""
    try:
        return game.board_view(state)
    except NotImplementedError:
        mover = state.current_player
        return {"kind": "text", "text": state.render(), "to_move": mover if mover in (0, 1) else None}


def squares(game: games.Game, state: State, action: int) -> list[str | None] | None:
    """`game.action_squares` as a list ([from, to]); None for a roll, a cube action or a game without a board view."""
    try:
        found = game.action_squares(state, action)
    except NotImplementedError:
        return None
    return None if found is None else list(found)


def turn_steps(game: games.Game, state: State, actions: tuple[int, ...] | list[int]) -> list[list[str | None] | None]:
    """The [from, to] of each action of a turn played from `state` (steps[i] belongs to actions[i]; None: no squares)."""
    out = []
    for a in actions:
        out.append(squares(game, state, a))
        state = state.apply(a)
    return out


class TurnListing(NamedTuple):
    """The legal whole turns from a position, as the session needs them (`turn_listing`)."""

    plays: list[games.Turn]  # one per distinct result: its first order of actions, as games.turns(distinct=True)
    listed: list[dict[str, Any]]  # the answer's "turns": {"actions", "text", "steps"} of each play
    orders: int  # how many orders of actions there are in all (len(games.turns(state)))
    results: frozenset[Hashable]  # the plays' afterstate keys: a move in any order must reach one of them


def turn_listing(game: games.Game, state: State) -> TurnListing:
    """Every legal whole turn from `state`, one per distinct result (its first order), by a transposition-merged walk."""
    # The walk goes depth by depth, each position's actions in increasing order, so each depth's partial turns come
    # in lexicographic order. A partial turn reaching a position already reached at the same depth is not expanded
    # again: every continuation from one position is the same, and the earlier order is the smaller, so the first
    # order of each result (what games.turns(state, distinct=True) keeps) goes through the partial turns kept. Each
    # distinct intermediate position is expanded once (a backgammon 1-1: thousands of orders, a few hundred plays).
    if state.is_terminal() or state.is_chance():
        return TurnListing([], [], 0, frozenset())
    mover = state.current_player
    # A partial turn: [actions, position, steps, how many orders reach the position at this depth].
    level: list[list[Any]] = [[(), state, (), 1]]
    best: dict[Hashable, tuple[tuple[int, ...], State, tuple]] = {}  # result key -> its first order
    orders = 0
    while level:
        nxt: list[list[Any]] = []
        seen: dict[Hashable, list[Any]] = {}
        for prefix, node, steps, count in level:
            for action in sorted(node.legal_actions()):
                child = node.apply(action)
                key = child.key()
                if child.current_player == mover:
                    merged = seen.get(key)
                    if merged is not None:  # a transposition of an earlier (smaller) order at this depth
                        merged[3] += count
                        continue
                    seen[key] = item = [(*prefix, action), child, (*steps, squares(game, node, action)), count]
                    nxt.append(item)
                    continue
                orders += count
                actions = (*prefix, action)
                kept = best.get(key)
                # Within a depth the first order found is the smallest; across depths compare (0, 5) < (1,).
                if kept is None or actions < kept[0]:
                    best[key] = (actions, child, (*steps, squares(game, node, action)))
        level = nxt
    found = sorted(best.values(), key=lambda t: t[0])
    plays = [games.Turn(actions, after) for actions, after, _ in found]
    listed = [
        {"actions": list(actions), "text": state.turn_to_string(actions), "steps": list(steps)}
        for actions, _, steps in found
    ]
    return TurnListing(plays, listed, orders, frozenset(best))


def check_save_name(name: object) -> str:
    """`name` if it is a plain file name (no folder, no '..', not hidden); SessionInputError saying what is accepted."""
    if not isinstance(name, str) or not name.strip():
        raise SessionInputError('save needs a file name, e.g. {"name": "game1.txt"}')
    bad = "/" in name or "\\" in name or name.startswith(".") or "\0" in name or name != name.strip()
    if bad or len(name) > 200 or any(ord(ch) < 32 for ch in name):
        raise SessionInputError(
            f"save name {name!r} is not a plain file name: no '/', '\\', '..' or leading '.', e.g. game1.txt"
        )
    return name


class WebSession:
    """One game between a person (or two, or none: watch) and agents, one request at a time."""

    def __init__(self, sid: str, spec: GameSpec, play: PlaySession, log: LogStream, mode: str) -> None:
        self.id = sid
        self.spec = spec
        self.play = play
        self.log = log
        self.mode = mode  # "play" or "watch"
        self.last: dict[str, Any] | None = None  # the last turn played: {"text", "steps"}
        self._legal: tuple[int, State, TurnListing] | None = None  # (len(steps), state, its listing) at a decision
        self._over_said = False
        # The per-game set-up of `PlaySession.play_one`, whose loop the requests replace.
        play.state = play.start if play.start is not None else play.game.initial_state()
        play.first_state = play.state
        play.steps, play.chance_at, play.rolled, play.turn_starts = [], [], [], []
        play.last_turn, play.last_from = (), None
        play.result_note, play.resigner, play.resign_points, play.pieces = "", None, 0, []
        play.board_fresh, play.game_start = False, 0
        play.show_board = lambda: None  # type: ignore[method-assign]  # the page draws the board
        self.settle()

    @classmethod
    def create(
        cls,
        sid: str,
        game: str,
        opponent: str | None = None,
        you: str = "first",
        seed: int | None = None,
        hint_agent: str | None = None,
        watch: list[str] | None = None,
        start: str | None = None,
    ) -> WebSession:
        """A new session (as `selfplay play` makes one); SessionInputError naming what is wrong with a choice."""
        try:
            spec = GameSpec.parse(game)
        except ValueError as e:
            raise SessionInputError(f"game: {first_line(e)}") from None
        if you not in YOU:
            raise SessionInputError(f"you: {you!r} is not first, second or random")
        if watch is not None and (len(watch) != 2 or not all(isinstance(w, str) and w for w in watch)):
            raise SessionInputError('watch takes two agent specs: ["minimax", "random"]')
        if watch is not None and (opponent is not None or hint_agent is not None):  # as `selfplay play --watch`
            raise SessionInputError("watch [A, B] has two agents play each other: give no opponent or hint_agent")
        log = LogStream()
        try:
            play = build_session(
                spec, opponent, you, seed, start, watch, 0.0, False, False, io.StringIO(), log, hint_agent=hint_agent
            )
        except (ValueError, OSError, RuntimeError, ImportError) as e:  # specs, checkpoints, a position
            raise SessionInputError(first_line(e)) from None
        return cls(sid, spec, play, log, "watch" if watch else "play")

    # --- the state machine ---------------------------------------------------------------------

    @property
    def state(self) -> State:
        """The current position."""
        return self.play.state

    @property
    def over(self) -> bool:
        """Whether the game has ended (by its rules or a resignation)."""
        return self.state.is_terminal() or self.play.resigner is not None

    @property
    def phase(self) -> str:
        """'human' (a person decides), 'agent' (an agent is to move: POST advance) or 'over'."""
        if self.over:
            return "over"
        return "human" if self.play.seats[self.state.current_player].human else "agent"

    def settle(self) -> None:
        """Roll the dice and play forced human turns until someone has a choice or the game is over."""
        play = self.play
        while not self.over:
            if self.state.is_chance():
                play.chance_step()  # seeded; an outcome rolled before an undo comes again
                continue
            seat = play.seats[self.state.current_player]
            if not seat.human:
                break
            listing = self._listing()
            if listing.orders == 1:  # forced (one order in all, as games.turns): not a decision, so undo goes back
                turn_start, only = self.state, listing.plays[0].actions  # past it (as the terminal)
                text = turn_start.turn_to_string(only)
                play.say(f"{seat.name}: only one legal move, played for you: {text}")
                self._play(only, f"{seat.name} plays {text}")
                continue
            if not play.turn_starts or play.turn_starts[-1] != len(play.steps):
                play.turn_starts.append(len(play.steps))
            break
        if self.over and not self._over_said:
            play.say(f"game over: {self.result}")
            self._over_said = True

    def legal_turns(self) -> list[games.Turn]:
        """Every legal order of every whole turn from here (`games.turns`, walked anew), for callers that count them."""
        return games.turns(self.state)  # the session itself needs only `_listing` (`selfplay bench web` counts these)

    def _listing(self) -> TurnListing:
        """`turn_listing` of the current position, kept until the position changes."""
        if self._legal is None or self._legal[0] != len(self.play.steps) or self._legal[1] is not self.state:
            self._legal = (len(self.play.steps), self.state, turn_listing(self.play.game, self.state))
        return self._legal[2]

    def accepts(self, actions: tuple[int, ...] | list[int]) -> bool:
        """Whether `actions`, in whatever order, are a legal whole turn from here (reaching a listed play's result)."""
        # Each action must be legal where it is played and the turn must end with the last one (not before): a
        # legal order reaches a listed result, and the key check keeps out a partial turn.
        state = self.state
        mover, node = state.current_player, state
        for a in actions:
            if node.current_player != mover:  # the turn ended before these actions did
                return False
            try:
                node = node.apply(a)
            except games.IllegalActionError:
                return False
        return node.current_player != mover and node.key() in self._listing().results

    def _play(self, actions: tuple[int, ...], text: str) -> None:
        """Apply a whole turn with the terminal's bookkeeping (the last move marked unless it ended a match's game)."""
        play = self.play
        turn_start, begun = self.state, len(play.steps)
        for a in actions:
            play.step(a)
        play.last_turn = tuple(actions) if play.game_start <= begun else ()
        play.last_from = turn_start
        self.last = {"text": text, "steps": turn_steps(play.game, turn_start, actions)}

    def move(self, actions: object) -> None:
        """The human to move plays a whole legal turn (or a cube action); SessionInputError and no change if not."""
        if self.phase != "human":
            raise SessionStateError(f"no move is yours now: {self._phase_words()}")
        if not isinstance(actions, list | tuple) or not actions or not all(type(a) is int for a in actions):
            raise SessionInputError('move takes {"actions": [int, ...]}: one of the session\'s turns or cube actions')
        state, seat = self.state, self.play.seats[self.state.current_player]
        if not self.accepts(actions):
            if is_cube_decision(state):
                words = ", ".join(f"{a} ({state.action_to_string(a)})" for a in state.legal_actions())
                raise SessionInputError(f"{actions} is not a legal cube action here; legal: {words}")
            raise SessionInputError(
                f"{actions} is not a legal whole turn here: give the actions of one of the"
                f" {self._listing().orders} legal turns"
                ' (the session\'s "turns", any order of the same moves)'
            )
        if is_cube_decision(state):
            text = f"{seat.name}: {state.action_to_string(actions[0])}"
        else:
            text = f"{seat.name} plays {state.turn_to_string(actions)}"
        self.play.say(text)
        self._play(tuple(actions), text)
        self.settle()

    def advance(self) -> None:
        """The agent to move plays its whole turn (or one cube decision), as `selfplay play` has it play."""
        if self.phase != "agent":
            raise SessionStateError(f"no agent is to move: {self._phase_words()}")
        play = self.play
        turn_start, begun = self.state, len(play.steps)
        seat = play.seats[turn_start.current_player]
        play.agent_turn()  # logs "O (minimax) plays b2  (value ...)" or "O (td:builtin): take  (...)"
        actions = play.steps[begun:]
        if is_cube_decision(turn_start):
            text = f"{seat.name}: {turn_start.action_to_string(actions[0])}"
        else:
            text = f"{seat.name} plays {turn_start.turn_to_string(actions)}"
        self.last = {"text": text, "steps": turn_steps(play.game, turn_start, actions)}
        self.settle()

    @property
    def can_undo(self) -> bool:
        """Whether `undo` would take something back (the terminal's rule: this turn, else the previous human turn)."""
        play = self.play
        if self.mode == "watch" or play.resigner is not None or not play.turn_starts:
            return False
        return len(play.steps) > play.turn_starts[-1] or len(play.turn_starts) >= 2

    def undo(self) -> None:
        """Take back to the human's last decision (`PlaySession.undo`); the dice rolled stay rolled."""
        if not self.can_undo:
            raise SessionStateError(
                "nothing to undo" + (" in a resigned game" if self.play.resigner is not None else "")
            )
        self.play.undo()  # logs "taken back"
        self.last = None
        self._over_said = False
        self.settle()

    def resign_options(self) -> list[dict[str, Any]]:
        """What the human to move may resign: [{"kind", "points", "text"}] ('single', 'gammon', 'backgammon' worth
        points in backgammon; 'match' in a match; 'single' with no points elsewhere), [] when no person is to move."""
        if self.phase != "human":
            return []
        return [self._resignation(kind)[0] for kind in self._resign_kinds()]

    def _resign_kinds(self) -> list[str]:
        """The kinds of resignation the game has here (`Game.resign_kinds`; 'match' in a match)."""
        view, kinds = self.state.cube, list(self.play.game.resign_kinds)
        match = view is not None and view.match_length > 0
        return (kinds or ["single"]) + (["match"] if match else [])

    def _resignation(self, kind: str) -> tuple[dict[str, Any], State | None]:
        """(the option {"kind", "points", "text"}, where play goes on after it: `Game.resign_game`) for the mover,
        worded as `PlaySession.resign` asks before it resigns."""
        play, state = self.play, self.state
        game, player = play.game, state.current_player
        seat, other = play.seats[player], play.seats[1 - player]
        if kind == "match":
            return {"kind": kind, "points": None, "text": f"{seat.name} resigns the match; {other.name} wins"}, None
        if not game.resign_kinds:  # resigning just loses the game
            return {"kind": kind, "points": None, "text": f"{seat.name} resigns; {other.name} wins"}, None
        points = game.resign_points(state, kind)
        after = game.resign_game(state, player, points)  # in a match: the next game, or the match's end
        won = f"{other.name} wins {points} point{'s' if points != 1 else ''}"
        if after is not None and after.is_terminal():  # the points reach the match length
            score = after.cube.score if after.cube is not None else (0, 0)
            won += f" and the match {score[1 - player]}-{score[player]}"
        text = f"{seat.name} resigns {RESIGN_WORDS.get(kind, kind)}; {won}"
        return {"kind": kind, "points": points, "text": text}, after

    def resign(self, kind: object = "single") -> None:
        """The human to move resigns (`kind` one of `resign_options`), with the terminal's rules: in a match a game
        resigned scores its points and the next game begins (no undo past it), 'match' concedes the match."""
        if self.phase != "human":
            raise SessionStateError(f"only the person to move may resign: {self._phase_words()}")
        kinds = self._resign_kinds()
        if kind not in kinds:
            raise SessionInputError(f"resign kind {kind!r}: give one of {', '.join(kinds)}")
        play, state = self.play, self.state
        option, after = self._resignation(str(kind))
        if after is not None and not after.is_terminal():  # a match goes on with the next game
            tags = play.game.resignation_tags(state, state.current_player, option["text"])
            play.next_game_after_resignation(after, tags, option["text"])
            self.last = None
        else:
            play.resign_points = option["points"] or 0
            play.result_note = option["text"]
            play.resigner = state.current_player
        self.settle()

    @property
    def result(self) -> str | None:
        """'X (you) wins (gammon, 2 points)', a resignation's words, or None while the game goes on."""
        if not self.over:
            return None
        return self.play.result_note or self.play.describe_result()

    def hint(self) -> dict[str, Any]:
        """The hint agent's suggestion for the human to move: {"lines": [...], "best": {"actions", "steps"} | None}."""
        if self.phase != "human":
            raise SessionStateError(f"a hint is for the person to move: {self._phase_words()}")
        play, state = self.play, self.state
        agent = play.hinter()
        if agent is None:
            line = "no agent to ask for a hint in a game between two humans (start the session with a hint_agent)"
            return {"lines": [line], "best": None}
        first, info = agent.act_with_info(state)  # one search: the move and what it was chosen by
        if is_cube_decision(state):
            captured, play.stdout = play.stdout, LogStream()  # cube_hint prints its table: keep it for the answer
            try:
                play.cube_hint(agent, info, first)
                lines = play.stdout.lines  # type: ignore[attr-defined]
            finally:
                play.stdout = captured
            return {"lines": lines, "best": {"actions": [first], "steps": [None]}}
        if info is not None and info.turns and self.accepts(list(info.turns[0][0])):
            ranked: dict[str, tuple[float, str]] = {}
            plies = info.turn_plies or (None,) * len(info.turns)
            for (actions, score), ply in zip(info.turns, plies, strict=True):  # best first; one line per move text
                ranked.setdefault(state.turn_to_string(actions), (score, "" if ply is None else f"  {ply}-ply"))
            lines = [f"hint ({info.unit}, best first):"]
            for i, (text, (score, depth)) in enumerate(list(ranked.items())[:HINT_MOVES], 1):
                lines.append(f"  {i}. {text:<24} {score:+.3f}{depth}")
            best = tuple(info.turns[0][0])
        else:
            after, moves = state.apply(first), [first]
            while not after.is_terminal() and after.current_player == state.current_player:
                a = agent.act(after)
                moves.append(a)
                after = after.apply(a)
            best = tuple(moves)
            lines = [f"hint: {state.turn_to_string(best)}{describe_evaluation(info, state)}"]
        return {"lines": lines, "best": {"actions": list(best), "steps": turn_steps(play.game, state, best)}}

    def _phase_words(self) -> str:
        """Why the request does not fit now: who is to move, or the result."""
        if self.over:
            return f"the game is over ({self.result})"
        seat = self.play.seats[self.state.current_player]
        return f"{seat.name} is to move" + ("" if seat.human else " (POST advance)")

    # --- records -------------------------------------------------------------------------------

    def record_text(self) -> str:
        """The game so far in the game's own record format (PDN, gnubg-style with Position IDs), as `save` writes it."""
        play = self.play
        tags = {"Event": "selfplay serve", "Date": time.strftime("%Y.%m.%d")}
        for p, seat in enumerate(play.seats):
            tags[play.game.player_names[p].capitalize() if p < 2 else f"player {p}"] = seat.name
        # A match's games before a resigned one are pieces of their own (no step joins them to the next game).
        pieces = [*play.pieces, (play.first_state, play.steps, play.resignation_tags())]
        return play.game.record_pieces_text(pieces, tags)

    def record_name(self) -> str:
        """A file name for the record's download: game.pdn, game.txt."""
        fmt = self.play.game.record_format
        return f"{self.play.game.name}.{'txt' if fmt == 'text' else fmt}"

    def save(self, folder: Path, name: object, replace: bool = False) -> str:
        """Write the record atomically to `folder`/`name` (a plain file name); SessionStateError if it exists and
        `replace` is not set."""
        name = check_save_name(name)
        path = Path(folder) / name
        if path.is_dir():
            raise SessionStateError(f"{name} is a folder in the save folder; give a file name such as game1.txt")
        if path.exists() and not replace:
            raise SessionStateError(f'{name} exists in the save folder; send {{"replace": true}} to replace it')
        try:
            atomic_write(path, self.record_text())
        except OSError as e:
            raise SessionStateError(f"could not save {name}: {e.strerror or e}") from None
        self.play.say(f"saved to {name}")
        return name

    # --- the answer ----------------------------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        """The Session object of docs/web.md: seats, board, phase, legal turns, log, result."""
        play, state, game = self.play, self.state, self.play.game
        humans = [p for p, s in enumerate(play.seats) if s.human]
        mover = state.current_player
        viewer = mover if mover in humans else (humans[0] if humans else 0)
        phase = self.phase
        turns: list[dict[str, Any]] = []
        cube_actions: list[dict[str, Any]] = []
        if phase == "human":
            if is_cube_decision(state):
                cube_actions = [{"action": a, "text": state.action_to_string(a)} for a in state.legal_actions()]
            else:
                turns = self._listing().listed  # one per distinct result: another order of its moves is accepted too
        view = board_view(game, state)
        return {
            "id": self.id,
            "game": str(self.spec),
            "kind": view.get("kind"),
            "mode": self.mode,
            "seats": [
                {"name": s.name, "human": s.human, "agent": None if s.agent is None else (s.agent.spec or s.agent.name)}
                for s in play.seats
            ],
            "board": view,
            "viewer": viewer,
            "to_move": mover if mover in (0, 1) else None,
            "phase": phase,
            "turns": turns,
            "cube_actions": cube_actions,
            "last": self.last,
            "log": list(self.log.lines),
            "result": self.result,
            "can_undo": self.can_undo,
            "resign_options": self.resign_options(),
            "record_name": self.record_name(),
        }

    def close(self) -> None:
        """Release the agents' processes and files."""
        for seat in self.play.seats:
            if seat.agent is not None:
                seat.agent.close()
        if self.play.hint_agent is not None:
            self.play.hint_agent.close()
