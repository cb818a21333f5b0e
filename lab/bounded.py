"""A cold derivation in a child process, killed at a deadline.

SymPy's ``expand`` and ``trigsimp`` cannot be interrupted from another thread,
and some robot files (seven joints with arbitrary twists) keep them busy for
many minutes past the simplification budget. Run in a child process, the
derivation is stopped at its deadline by killing the child. The child gets the
robot spec (pickled, from this process) on stdin and answers with the
derivation's cache payload (JSON) on stdout.

Run as ``python -m lab.bounded``: that child.
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

from errors import ControllerError

PROJECT_DIR = Path(__file__).resolve().parent.parent


class DerivationTimeout(ControllerError):
    """A cold derivation that did not finish within its deadline."""


def derive_payload(spec, key: str, budget_s: float, deadline_s: float) -> dict:
    """The payload (:func:`lab.derivation._to_payload`) of a cold derivation of ``spec``."""
    request = pickle.dumps((spec, key, budget_s))
    try:
        done = subprocess.run([sys.executable, "-m", "lab.bounded"], input=request,
                              capture_output=True, timeout=deadline_s, cwd=PROJECT_DIR)
    except subprocess.TimeoutExpired:  # subprocess.run has killed the child
        raise DerivationTimeout(
            f"the symbolic derivation of {spec.name} ({spec.n} joints) did not finish within "
            f"{deadline_s:g} s and was stopped; the lab derives the shipped robots in seconds, "
            "arbitrary twist angles can keep SymPy busy far longer") from None
    if done.returncode != 0:
        last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"the derivation's child process failed: {last}")
    return json.loads(done.stdout)


def _child() -> int:
    from lab.derivation import _derive_cold, _to_payload

    spec, key, budget_s = pickle.loads(sys.stdin.buffer.read())  # from our own parent
    json.dump(_to_payload(_derive_cold(spec, key, budget_s)), sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(_child())
