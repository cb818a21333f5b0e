"""The CLI in a child process that reports its own time and peak memory (issue 20 item 3).

An input over a bound must be refused within seconds and a few hundred MB; a
test that measures that in its own process would, before the fix, take the
machine's memory with it. The child imports the toolbox and loads the ER50
first, and the planner's numba kernels, which the model no longer imports (seconds
and about 80 MB that are no input's cost), then times ``main.main`` alone and
reports its peak resident memory (``VmHWM``, warm-up included: what the
operator's process holds). Its address space is capped well above the bound,
so a defect ends in a MemoryError (exit 3) instead of swapping, and a
deadline ends one that hangs.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from dataclasses import dataclass

from cli_run import ROOT

ADDRESS_SPACE_CAP_BYTES = 2 * 2**30  # the warmed-up process maps about 0.9 GB

_CHILD = r"""
import contextlib, io, json, sys, time
sys.path.insert(0, sys.argv[1])
import main
from robot_model import load_robot
load_robot("er50")
import numba, motion.path_kernels  # the planner (and numba: its loops compile where loaded)
def resident(field):
    return int(open("/proc/self/status").read().split(field + ":")[1].split()[0]) * 1024
before = resident("VmRSS")
out, err = io.StringIO(), io.StringIO()
started = time.perf_counter()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
    code = main.main(json.loads(sys.argv[2]))
seconds = time.perf_counter() - started
# VmHWM: this process's own peak (ru_maxrss would start at the forking parent's size, and
# pytest's grows through a session: 459 MB seen for a 235 MB child)
peak = resident("VmHWM")
print(json.dumps({"code": code, "out": out.getvalue(), "err": err.getvalue(),
                  "seconds": seconds, "peak_bytes": peak, "added_bytes": peak - before}))
"""


@dataclass(frozen=True)
class Measured:
    code: int
    out: str
    err: str
    seconds: float  # main.main alone [s]
    peak_bytes: int  # the child's peak resident memory
    # ... beyond what it held before main.main (the imports and the robot: their size varies
    # with the page cache, 235 or 303 MB seen for the same child, the input's cost does not)
    added_bytes: int = 0

    @property
    def err_lines(self) -> list[str]:
        return self.err.strip().splitlines()

    def assert_refused_within(self, seconds: float, added_bytes: int, *fragments: str) -> None:
        """Exit 2 with one 'error:' line holding every fragment, within the bounds: the time
        of main.main, the memory it added to the process's start-up."""
        assert self.code == 2, (self.code, self.out[:300], self.err[:300])
        assert len(self.err_lines) == 1 and self.err_lines[0].startswith("error: "), self.err
        for fragment in fragments:
            assert fragment in self.err, (fragment, self.err)
        assert self.seconds <= seconds, self.seconds
        assert self.added_bytes <= added_bytes, \
            f"{self.added_bytes / 2**20:.0f} MB added (peak {self.peak_bytes / 2**20:.0f} MB)"


def _cap_address_space() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_CAP_BYTES, ADDRESS_SPACE_CAP_BYTES))


def run_measured(*argv, timeout_s: float = 60.0) -> Measured:
    command = [sys.executable, "-c", _CHILD, str(ROOT), json.dumps([str(a) for a in argv])]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=timeout_s,
                          preexec_fn=_cap_address_space)
    if done.returncode != 0:  # the child itself failed (killed, out of memory outside main)
        return Measured(done.returncode, done.stdout[-2000:], done.stderr[-2000:], float("inf"),
                        0)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    return Measured(report["code"], report["out"], report["err"], report["seconds"],
                    report["peak_bytes"], report["added_bytes"])
