"""The C export's range tests read from (cos, sin) (``unit_verdict`` of fits_range.c, the
double build's) decide as the numba kernels do at the joint limits: poses whose J1, J2, J3
or J5 lies at a limit, within its 1e-9 rad slack, just past it and around the 1e-8 margin of
the cosine test (up to 6e-8 rad at J1's 170 deg half width), listed through the C library
and through numba, must agree to the bit (tests/test_lean_solve.py does so on random poses,
which come this near a limit too rarely to tell)."""

from __future__ import annotations

import numpy as np

from robot_model import load_robot

# past a limit [rad]: inside the slack, just outside it, around the cosine test's margin
OFFSETS = (-1e-7, -3e-8, -1e-8, -2e-9, -5e-10, 0.0, 5e-10, 2e-9, 1e-8, 3e-8, 1e-7)
CHECKED = (0, 1, 2, 4)  # the joints the spherical solve tests in its loop (J4, J6: later)


def test_the_range_tests_at_the_limits_are_the_numba_kernels(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    c_model = load_robot("er50", toolbox=False, ik_in_c=True)
    numba_model = load_robot("er50", toolbox=False)
    assert c_model._c_library is not None and numba_model._c_library is None
    rng = np.random.default_rng(2121)
    lower, upper = c_model.limits[:, 0], c_model.limits[:, 1]
    rows = []
    for joint in CHECKED:
        for side, limit in ((-1.0, lower[joint]), (1.0, upper[joint])):
            for offset in OFFSETS:
                q = rng.uniform(lower, upper, size=(2, c_model.n))
                q[:, joint] = limit + side * offset  # positive offsets lie outside
                rows.append(q)
    q = np.concatenate(rows)
    targets = c_model.fk(q)
    listed = 0
    for target, ref in zip(targets, rng.uniform(lower, upper, size=(len(q), c_model.n)),
                           strict=True):
        ours = c_model.ik_all_detailed(target, respect_limits=True, q_ref=ref)
        theirs = numba_model.ik_all_detailed(target, respect_limits=True, q_ref=ref)
        np.testing.assert_array_equal(ours.q, theirs.q)
        np.testing.assert_array_equal(ours.labels, theirs.labels)
        np.testing.assert_array_equal(ours.within, theirs.within)
        np.testing.assert_array_equal(ours.left_out, theirs.left_out)
        listed += len(ours.q)
    assert listed > len(q)  # (the poses are reachable: most list several solutions)
