"""Run the CLI in this process (``main.main``) or in a subprocess, and check its contract.

In-process runs cost no toolbox import (a subprocess pays 3-5 s for it); the
contract (exit code, one ``error:`` line on stderr, never a traceback) is the
same either way. RuntimeWarnings are errors in process: a numpy overflow warning is a
failure of input checking, and shows as an internal error (exit 3).
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Run:
    code: int
    out: str
    err: str
    seconds: float

    @property
    def err_lines(self) -> list[str]:
        return self.err.strip().splitlines()

    def assert_refused(self, *fragments: str) -> None:
        """Exit 2, nothing on stdout, one 'error:' line on stderr holding every fragment."""
        assert self.code == 2, (self.code, self.out, self.err)
        assert self.out == "" and "Traceback" not in self.err
        assert len(self.err_lines) == 1 and self.err_lines[0].startswith("error: "), self.err
        for fragment in fragments:
            assert fragment in self.err, (fragment, self.err)


def run_main(*argv) -> Run:
    import main

    out, err = io.StringIO(), io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # numpy overflow, invalid value
        try:
            code = main.main([str(a) for a in argv])
        except SystemExit as exc:  # --help: argparse prints and exits, as in a process
            code = exc.code or 0
    return Run(code, out.getvalue(), err.getvalue(), time.perf_counter() - started)


def run_process(*argv, env=None, timeout_s: float = 60.0) -> Run:
    started = time.perf_counter()
    done = subprocess.run([sys.executable, str(ROOT / "main.py"), *map(str, argv)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=timeout_s)
    return Run(done.returncode, done.stdout, done.stderr, time.perf_counter() - started)
