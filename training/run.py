"""A learner's run folder, and the one way the platform writes a file that matters: atomically.

`RunFolder` names a run's files (config.toml, metrics.jsonl, checkpoints/iter-N.pt, latest.pt,
best.pt) and holds the one guard all learners share: a new run refuses a folder holding one,
`--resume` refuses a folder with nothing to resume, and neither writes anything first.

Every metrics row gets `cpu_s`: the CPU seconds the run has spent so far (`CpuClock`), this process
and its worker processes, carried across `--resume`d chunks from the last row kept.

`atomic_write(path, data)` and `atomic_target(path)` write into a temporary file beside the
destination and rename it over the destination only when the write finished, so a crash
never leaves a half-written checkpoint, table, plot or record behind (and never a temp file).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_target(path: str | Path) -> Iterator[Path]:
    """A temporary path beside `path` (same suffix) to write to; renamed onto `path` on success, removed on failure."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a directory; give a file name")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"{path.parent} does not exist (the folder for {path.name})")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:  # on disk before the rename, so a crash cannot leave an empty file
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_writable(path: str | Path, flag: str, folder: bool = False, make_parents: bool = False) -> None:
    """ValueError (one line, naming `flag`) unless the command will be able to write `path`, checked before any work.

    A file: not a folder, its folder there (or, `make_parents`, makeable), a file already there writable.
    `folder`: a folder there or makeable. Makeable: its nearest existing ancestor is a folder that takes
    new files. Whether a folder takes files is tried (a temporary file made and removed at once), so
    permissions, read-only mounts and full quotas all count, whoever runs it.
    """
    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise ValueError(f"{flag} {path} is a file, not a folder")
    elif path.is_dir():
        raise ValueError(f"{flag} {path} is a folder; give a file name")
    probe = path if folder else path.parent
    if not (folder or make_parents) and not probe.is_dir():
        raise ValueError(f"{flag} {path}: the folder {probe} does not exist")
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise ValueError(f"{flag} {path}: {probe} is a file, not a folder")
    if not folder and path.is_file() and not os.access(path, os.W_OK):
        raise ValueError(f"{flag} {path}: the file is read-only")
    try:
        fd, name = tempfile.mkstemp(prefix=".selfplay-write-test.", dir=probe)
    except OSError as e:
        raise ValueError(f"{flag} {path}: cannot write in {probe} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(name)


def atomic_write(path: str | Path, data: bytes | str) -> None:
    """Write `data` (text as UTF-8) to `path` atomically."""
    with atomic_target(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_PROC = Path("/proc")


def process_cpu_seconds() -> float:
    """CPU seconds (user + system) of this process, its children waited for, and its live descendants.

    `os.times()` (portable) counts this process and the children it has reaped; where Linux's /proc is
    there, the live descendants (pool workers, a gnubg subprocess) are added from /proc/PID/stat: each
    one's utime + stime + the cutime + cstime of its own reaped children. Elsewhere a worker counts once
    it has exited and been joined. Processes on other machines (a Ray cluster) are not counted.
    """
    own = os.times()
    total = own.user + own.system + own.children_user + own.children_system
    return total + _live_descendants_cpu(os.getpid())


def _live_descendants_cpu(root: int) -> float:
    if not (_PROC / "self" / "stat").is_file():
        return 0.0
    children: dict[int, list[int]] = {}
    ticks: dict[int, int] = {}
    for entry in _PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            text = (entry / "stat").read_text()
        except OSError:  # it exited while we looked
            continue
        fields = text[text.rfind(")") + 2 :].split()  # after "pid (comm) ": state, ppid, ... (comm may hold ")")
        pid, ppid = int(entry.name), int(fields[1])
        children.setdefault(ppid, []).append(pid)
        ticks[pid] = sum(int(f) for f in fields[11:15])  # utime, stime, cutime, cstime
    total, todo = 0, list(children.get(root, []))
    while todo:
        pid = todo.pop()
        total += ticks[pid]
        todo.extend(children.get(pid, []))
    return total / os.sysconf("SC_CLK_TCK")


def metric_lines(path: Path) -> list[tuple[str, Any]]:
    """(line, parsed JSON) for each non-blank line of a metrics file ([] when there is none). A run killed while
    appending leaves its last line cut short: not data yet, so it is skipped; a bad line before the last is a
    ValueError naming the file and the line."""
    if not path.is_file():
        return []
    lines = [(n, line) for n, line in enumerate(path.read_text().splitlines(), 1) if line.strip()]
    out = []
    for i, (n, line) in enumerate(lines):
        try:
            out.append((line, json.loads(line)))
        except json.JSONDecodeError:
            if i < len(lines) - 1:
                raise ValueError(f"{path}: line {n} is not a JSON row ({line[:40]!r})") from None
    return out


class CpuClock:
    """The CPU seconds a run has spent: `carried` (earlier chunks) + what this process tree spent since it started."""

    def __init__(self, carried: float = 0.0, start: float | None = None):
        self.carried = float(carried)
        self.start = process_cpu_seconds() if start is None else start  # the tree's reading when the run began
        self.last = self.carried

    def seconds(self) -> float:
        """The run's CPU seconds so far (never less than at the previous call: an orphaned worker leaves the tree)."""
        self.last = max(self.last, self.carried + process_cpu_seconds() - self.start)
        return round(self.last, 3)


def check_more_to_do(path: str | Path, done: int, total: int, flag: str, unit: str, other_work: str = "") -> None:
    """ValueError (one line) when a resumed run is already at (or past) its total: there would be nothing to train.

    `--games` (`--iterations`) is the total a resumed run trains to, not how many more, so asking a run at 900
    games for `--games 300` would silently do nothing. With `other_work` (e.g. "exporting"), the resume still
    has something to do: the same line goes to stderr as a note instead.
    """
    if done >= total:
        line = (f"nothing to train: the run in {path} is at {done} {unit} and {flag} {total} is the total to "
                f"train to (not how many more): give {flag} above {done} to go on")  # fmt: skip
        if not other_work:
            raise ValueError(line)
        print(f"note: {line}; {other_work} only", file=sys.stderr)


class RunFolder:
    """A learner's run folder: config.toml, metrics.jsonl, checkpoints/iter-N.pt, latest.pt, best.pt.

    `open(resume)` is the one guard every learner uses: a new run refuses a folder that already
    holds one, and a resume refuses a folder without the resume point, before anything is written.
    Its CPU clock starts when the folder object is made (again at `open`); `append_metrics` stamps
    every row with `cpu_s`, carried on from the last row already in metrics.jsonl (a resume point).
    """

    def __init__(self, path: str | Path, marker: str = "latest.pt", width: int = 8):
        self.path = Path(path)
        self.marker = self.path / marker  # the file that says a run is here (and where it resumes from)
        self.width = width  # digits of the step in checkpoint names (AlphaZero: 4, TD: 8)
        self.clock: CpuClock | None = None  # made at the first row, carrying on from the rows kept
        self._cpu_at_open = process_cpu_seconds()

    @property
    def config(self) -> Path:
        """config.toml: the run's full config."""
        return self.path / "config.toml"

    @property
    def metrics(self) -> Path:
        """metrics.jsonl: one JSON row per evaluation or iteration."""
        return self.path / "metrics.jsonl"

    @property
    def latest(self) -> Path:
        """latest.pt: everything needed to resume."""
        return self.path / "latest.pt"

    @property
    def best(self) -> Path:
        """best.pt: the best network so far."""
        return self.path / "best.pt"

    @property
    def checkpoints(self) -> Path:
        """The folder of the evaluated checkpoints."""
        return self.path / "checkpoints"

    def checkpoint(self, step: int) -> Path:
        """checkpoints/iter-NNNN.pt of `step`."""
        return self.checkpoints / f"iter-{step:0{self.width}d}.pt"

    def holds_run(self) -> bool:
        """Whether a run was started here (its resume point or its metrics exist)."""
        return self.marker.exists() or self.metrics.exists()

    def check(self, resume: bool, resumable: bool = True) -> None:
        """ValueError (one line) when a new run would overwrite one, or a resume has nothing to resume.

        `resumable=False`: the learner has no --resume, so the refusal does not offer it.
        """
        if resume and not self.marker.is_file():
            raise ValueError(f"cannot resume: {self.path} has no {self.marker.name} (start it without --resume)")
        if not resume and self.holds_run():
            if not resumable:
                raise ValueError(f"{self.path} already holds a run, and this learner cannot resume one: "
                                 "choose another --out (or delete that folder)")  # fmt: skip
            raise ValueError(f"{self.path} already holds a run: pass --resume to continue it, or choose another --out")
        check_writable(self.path, "--out", folder=True)

    def open(self, resume: bool, resumable: bool = True) -> RunFolder:
        """Check (see `check`), then create the folder."""
        self.check(resume, resumable)
        self.path.mkdir(parents=True, exist_ok=True)
        self._cpu_at_open = process_cpu_seconds()
        return self

    def write_config(self, text: str) -> None:
        """Write config.toml (atomically)."""
        atomic_write(self.config, text)

    def cpu_seconds(self) -> float:
        """The run's CPU seconds so far: the last kept row's `cpu_s` + this process tree's since the folder was opened."""
        if self.clock is None:
            rows = self.read_metrics()
            self.clock = CpuClock(rows[-1].get("cpu_s", 0.0) if rows else 0.0, start=self._cpu_at_open)
        return self.clock.seconds()

    def append_metrics(self, row: dict[str, Any]) -> None:
        """Append one row to metrics.jsonl, with `cpu_s` (the run's CPU seconds so far) unless it has one."""
        row.setdefault("cpu_s", self.cpu_seconds())
        with self.metrics.open("a") as f:
            f.write(json.dumps(row) + "\n")

    def read_metrics(self) -> list[dict[str, Any]]:
        """Every row of metrics.jsonl (none when there is no file); a half-written last row is left out."""
        return [row for _, row in self._metric_lines()]

    def truncate_metrics(self, key: str, done: int) -> None:
        """Keep only the rows with row[key] <= done (a resumed run drops what it will redo, and a half-written row)."""
        if self.metrics.is_file():
            kept = [line for line, row in self._metric_lines() if row[key] <= done]
            atomic_write(self.metrics, "".join(line + "\n" for line in kept))

    def _metric_lines(self) -> list[tuple[str, dict[str, Any]]]:
        """(line, row) for each row of metrics.jsonl (metric_lines)."""
        return metric_lines(self.metrics)
