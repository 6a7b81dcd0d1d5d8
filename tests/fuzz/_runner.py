"""Run reader cases in a capped worker process; classify each outcome.

Outcomes: ``ok`` (read, all values finite), ``nan`` (read, but non-finite values were
accepted), ``brdf_error`` (refused with a BRDFError: the wanted answer for a bad file),
``exception`` (any other exception: a traceback for the user), ``hang`` (no answer
within the time limit: the worker is killed), ``crash`` (the worker died by a signal).
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
from pathlib import Path

WORKER = Path(__file__).with_name("_worker.py")


class Worker:
    """One reader process under a time and address-space limit, restarted on need."""

    def __init__(self, code_root: str | Path, timeout: float = 10.0, budget: int = 2 << 30,
                 env: dict | None = None):
        self.root, self.timeout, self.budget = str(code_root), float(timeout), int(budget)
        self.env = dict(env or {})  # extra environment of the worker (BRDF_MEMORY_BUDGET)
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        env = dict(os.environ, PYTHONPATH=self.root, PYTHONHASHSEED="0", **self.env)
        self.proc = subprocess.Popen(
            [sys.executable, str(WORKER), str(self.budget)], cwd=self.root, env=env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            text=True, bufsize=1)
        line = self._readline(120.0)
        if line is None or "ready" not in line:
            raise RuntimeError("fuzz worker did not start")

    def _readline(self, timeout: float) -> str | None:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        return self.proc.stdout.readline() if ready else None

    def run(self, reader: str, path: str | Path, timeout: float | None = None,
            **extra: str) -> dict:
        """Outcome of ``reader`` on ``path`` within ``timeout`` s (default the worker's);
        ``extra``: more arguments of the reader, e.g. ``data=`` for ``resume``."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        req = {"reader": reader, "path": str(path), **{k: str(v) for k, v in extra.items()}}
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        line = self._readline(self.timeout if timeout is None else float(timeout))
        if line:
            ans = json.loads(line)
            if ans["outcome"] == "ok" and ans["nan"]:
                ans["outcome"] = "nan"
            return ans
        if line is None:  # no answer in time
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            return {"outcome": "hang"}
        rc = self.proc.wait()
        self.proc = None
        return {"outcome": "crash", "type": f"exit {rc}"}

    def close(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None
