"""The script GNU Backgammon runs inside its embedded Python (`gnubg -t -q -r -p gnubg_script.py`).

It is not imported by selfplay: `selfplay.baselines.gnubg.Gnubg` starts gnubg with it and talks to it by
JSON lines. Requests arrive on stdin; each answer is one JSON line on a private copy of the
original stdout after the marker `@selfplay@ `, while gnubg's own chatter (banners, boards) goes to /dev/null. Requests:
  {"op": "ping"}                                        -> {"ok": true}
  {"op": "best", "board": B, "dice": [d1, d2], "ec": EC[, "ci": CI][, "mf": MF]}
                                                       -> {"move": [from, to, ...]} (1-based, bar 25, off 0)
  {"op": "cube", "board": B, "ci": CI, "ec": EC}         -> {"cube": [optimal, no double, double/take, double/drop],
                                                             "action": gnubg's text, "mwc": the same four as MWC (matches)}
  {"op": "moves", "items": [[pid, d1, d2], ...]}        -> {"moves": [[[text, after_pid], ...], ...]}
  {"op": "hintfilter"}                                 -> {"filter": MF} (gnubg's current move filter, as MF rows)
  {"op": "board", "pid": pid}                          -> {"board": B} (gnubg's reading of a Position ID)
  {"op": "eval", "boards": [B, ...], "ec": EC}          -> {"equity": [e, ...]} (cubeless, for the side on roll)
  {"op": "analyse", "plays": [[turn, d1, d2, pid, move], ...], "plies": n} -> {"moves": [{"board", "skill", "luck"}]}
  {"op": "hints", "items": [[pid, d1, d2], ...]}        -> {"hints": [[[after_pid, equity], ...], ...]} (0-ply hint)
  {"op": "probs", "board": B, "ec": EC[, "ci": CI]}      -> {"probs": [win, win gammon, win bg, lose gammon, lose bg]}
  {"op": "met", "length": n}                           -> {"pre": n x n rows, "post": [player 0's, player 1's]} (gnubg's MET)
  {"op": "quit"}
B is gnubg's board: [opponent's 25, on-roll's 25], each point 1..24 then the bar, own frame.
EC is an evaluation context dict (cubeful, plies, deterministic, prune, noise). CI is a cube-info dict
(cube, cubeowner -1/0/1, move, matchto, score, crawford, jacoby, beavers, bgv); default: money, centred, no Jacoby.
MF is a move filter as [ply, level, accept, extra, threshold] rows (default: gnubg's current filter, normal).
Errors come back as {"error": "..."}.
"""

import json
import os
import sys

import gnubg  # noqa: F401 - provided by the gnubg executable

MARK = "@selfplay@ "  # answers start with this; gnubg's banner may precede them
_proto = os.fdopen(os.dup(1), "w")
_null = os.open(os.devnull, os.O_WRONLY)
os.dup2(_null, 1)


def _send(obj):
    _proto.write(MARK + json.dumps(obj) + "\n")
    _proto.flush()


for _c in (
    "set player 0 human",
    "set player 1 human",
    "set jacoby off",
    "set display off",
    "set evaluation chequerplay evaluation plies 0",
    "set evaluation chequerplay evaluation cubeful off",
    "set evaluation chequerplay evaluation noise 0",
):
    gnubg.command(_c)
gnubg.command("new session")
gnubg.command("new game")
_cubeinfo = gnubg.cubeinfo(1, -1, 0, 0)  # money game, centered cube, no Jacoby: gammons count


def _ci(ci):
    """A cube-info dict for gnubg (the module default when None): tuples where gnubg wants them."""
    if ci is None:
        return _cubeinfo
    out = dict(ci)
    out["score"] = tuple(out.get("score", (0, 0)))
    return out


def _movefilters(rows):
    """gnubg's move-filter list (as gnubg.getevalhintfilter() writes it) from [ply, level, accept, extra, threshold] rows."""
    return [
        {"ply": int(p), "level": int(lv), "acceptmoves": int(a), "extramoves": int(x), "threshold": float(t)}
        for p, lv, a, x, t in rows
    ]


def _after(board, pairs):
    """Apply (from, to) checker moves for the side on roll; the opponent's blots are hit."""
    opp, me = list(board[0]), list(board[1])
    for frm, to in pairs:
        me[frm - 1] -= 1
        if to > 0:
            me[to - 1] += 1
            if opp[24 - to] == 1:
                opp[24 - to] = 0
                opp[24] += 1
    return (opp, me)


def _set_and_hint(pid, d1, d2):
    """(gnubg's board, its hint list) after setting the position with the side on roll and the dice."""
    gnubg.command("set turn 0")
    gnubg.command("set board " + pid)
    gnubg.command(f"set dice {d1} {d2}")
    board = gnubg.board()
    if gnubg.positionid(board) != pid:
        raise ValueError(f"gnubg set up {gnubg.positionid(board)}, not {pid}")
    try:
        return board, gnubg.hint(100000)["hint"]
    except Exception:  # noqa: BLE001 - gnubg raises a bare Exception when there is no legal move
        return board, []


def _moves(pid, d1, d2):
    """gnubg's distinct legal plays for the position and roll, each with its afterstate's Position ID."""
    board, hints = _set_and_hint(pid, d1, d2)
    out = []
    for h in hints:
        pairs = gnubg.parsemove(h["move"])
        out.append([h["move"], gnubg.positionid(_after(board, pairs))])
    return out


def _hints(pid, d1, d2):
    """Every legal play's cubeless 0-ply equity for the side on roll (gnubg's hint), keyed by afterstate Position ID."""
    board, hints = _set_and_hint(pid, d1, d2)
    return [[gnubg.positionid(_after(board, gnubg.parsemove(h["move"]))), h["equity"]] for h in hints]


def _analyse(plays, plies):
    """gnubg's own analysis of a cubeless money game: each play's skill mark and luck, in order.

    `plays` are [turn (0/1), d1, d2, Position ID before the play, move text or "" for no move].
    """
    for c in (
        f"set analysis chequerplay evaluation plies {int(plies)}",
        "set analysis chequerplay evaluation cubeful off",
        "set analysis chequerplay evaluation noise 0",
        "set analysis cube off",
        "set analysis luck on",
        "set analysis luckanalysis plies 0",
        "set analysis luckanalysis cubeful off",
        "set automatic game off",
        "set analysis threshold doubtful 0.04",
        "set analysis threshold bad 0.08",
        "set analysis threshold verybad 0.16",
    ):
        gnubg.command(c)
    gnubg.command("new game")
    for i, (turn, d1, d2, pid, move) in enumerate(plays):
        if i == 0:
            gnubg.command(f"set turn {int(turn)}")
        gnubg.command(f"set dice {int(d1)} {int(d2)}")
        now = gnubg.positionid(gnubg.board())
        if pid and now != pid:
            raise ValueError(f"play {i + 1}: gnubg has {now}, the game has {pid}")
        gnubg.command(("move " + move) if move else "move")
    gnubg.command("analyse game")
    match = gnubg.match(analysis=1) or {}
    played = [g["game"] for g in match.get("games", []) if any(r.get("action") == "move" for r in g["game"])]
    if not played:
        raise ValueError("gnubg recorded no move of the game")
    records = played[-1]  # the game just entered (gnubg may have opened the next one after it ended)
    out = []
    for r in records:
        if r.get("action") == "move" and r.get("move"):
            a = r.get("analysis", {})
            out.append({"board": r.get("board"), "skill": a.get("skill", "") or "", "luck": a.get("luck-value")})
    gnubg.command("new game")  # a game in progress again, for the requests that set up boards
    return out


def _handle(req):
    op = req.get("op")
    if op == "ping":
        return {"ok": True}
    if op == "best":
        board = (tuple(req["board"][0]), tuple(req["board"][1]))
        args = [board, _ci(req.get("ci")), req["ec"], tuple(req["dice"])]
        if "mf" in req:
            args.append(_movefilters(req["mf"]))
        return {"move": list(gnubg.findbestmove(*args))}
    if op == "cube":
        board = (tuple(req["board"][0]), tuple(req["board"][1]))
        ci = _ci(req["ci"])
        r = gnubg.cfevaluate(board, ci, req["ec"])
        out = {"cube": [float(x) for x in r[:4]], "action": r[5]}
        if ci["matchto"]:
            out["mwc"] = [float(gnubg.eq2mwc(float(x), ci)) for x in r[:4]]
        return out
    if op == "hintfilter":
        return {
            "filter": [
                [f["ply"], f["level"], f["acceptmoves"], f["extramoves"], f["threshold"]]
                for f in gnubg.getevalhintfilter()
            ]
        }
    if op == "board":
        return {"board": [list(side) for side in gnubg.positionfromid(req["pid"])]}
    if op == "moves":
        return {"moves": [_moves(pid, d1, d2) for pid, d1, d2 in req["items"]]}
    if op == "analyse":
        return {"moves": _analyse(req["plays"], req.get("plies", 0))}
    if op == "hints":
        return {"hints": [_hints(pid, d1, d2) for pid, d1, d2 in req["items"]]}
    if op == "probs":
        board = (tuple(req["board"][0]), tuple(req["board"][1]))
        return {"probs": [float(x) for x in gnubg.evaluate(board, _ci(req.get("ci")), req["ec"])[:5]]}
    if op == "met":
        table = gnubg.met(int(req.get("length", 25)))
        post = table[1] if len(table) == 2 else table[1:3]  # [pre, [post 0, post 1]] or [pre, post 0, post 1]
        return {"pre": [[float(x) for x in row] for row in table[0]], "post": [[float(x) for x in r] for r in post]}
    if op == "eval":
        eqs = []
        for b in req["boards"]:
            board = (tuple(b[0]), tuple(b[1]))
            eqs.append(gnubg.evaluate(board, _cubeinfo, req["ec"])[5])
        return {"equity": eqs}
    return {"error": f"unknown request {op!r}"}


_send({"ready": True})
for _line in sys.stdin:
    _line = _line.strip()
    if not _line:
        continue
    try:
        _req = json.loads(_line)
    except ValueError as _e:
        _send({"error": f"bad request: {_e}"})
        continue
    if _req.get("op") == "quit":
        break
    try:
        _send(_handle(_req))
    except Exception as _e:  # noqa: BLE001 - every failure goes back to the caller as text
        _send({"error": f"{type(_e).__name__}: {_e}"})
