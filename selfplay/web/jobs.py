"""Background jobs of `selfplay serve` (a stored game's analysis): a thread each, polled for progress."""

from __future__ import annotations

import logging
import secrets
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from selfplay.web.session import SessionStateError, first_line

log = logging.getLogger("selfplay.web")

# A job's work: called with a progress function (called with the count of units just finished) and a function
# that sets the total; returns the job's JSON result.
Work = Callable[[Callable[[int], None], Callable[[int], None]], dict[str, Any]]


@dataclass
class Job:
    """One background computation: its progress (done of total), state and result or one-line error."""

    id: str
    key: Any  # what it computes (a repeated request for the same key gets this job)
    state: str = "running"  # "running", "done" or "failed"
    done: int = 0
    total: int = 0
    result: dict[str, Any] | None = None
    error: str | None = None
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def to_json(self) -> dict[str, Any]:
        """{"id", "state", "done", "total", "analysis", "error"} (docs/web.md, GET /api/jobs/JOB)."""
        with self.lock:
            return {"id": self.id, "state": self.state, "done": self.done, "total": self.total,
                    "analysis": self.result, "error": self.error}  # fmt: skip


class JobTable:
    """The jobs of one app: started in threads, kept until `cap` newer ones push the oldest finished out."""

    def __init__(self, cap: int = 50, running: int = 2) -> None:
        self.cap = cap
        self.running = running  # at most this many at once: an analysis keeps a core busy
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()

    def start(self, key: Any, work: Work) -> Job:
        """The job computing `key`: the one already running or done, else a new thread running `work`
        (SessionStateError when `running` jobs are already running)."""
        with self._lock:
            for job in self._jobs.values():
                if job.key == key and job.state != "failed":
                    return job
            if sum(j.state == "running" for j in self._jobs.values()) >= self.running:
                raise SessionStateError(f"{self.running} analyses are running; ask again when one has finished")
            job = Job(secrets.token_urlsafe(12), key)
            self._jobs[job.id] = job
            finished = [j for j in self._jobs.values() if j.state != "running"]
            while len(self._jobs) > self.cap and finished:
                self._jobs.pop(finished.pop(0).id)
        threading.Thread(target=self._run, args=(job, work), daemon=True, name=f"job-{job.id}").start()
        return job

    def get(self, job_id: str) -> Job | None:
        """The job of this id, or None."""
        with self._lock:
            return self._jobs.get(job_id)

    @staticmethod
    def _run(job: Job, work: Work) -> None:
        def progress(n: int) -> None:
            with job.lock:
                job.done = min(job.done + n, job.total) if job.total else job.done + n

        def total(n: int) -> None:
            with job.lock:
                job.total = n

        try:
            result = work(progress, total)
        except Exception as e:  # a job's failure is its answer, one line; the server goes on
            log.exception("job %s failed", job.id)
            with job.lock:
                job.state, job.error = "failed", first_line(e)
            return
        with job.lock:
            job.state, job.result, job.done = "done", result, job.total
