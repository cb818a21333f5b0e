"""The C export (issue 21) against the Python solver: every robot's NAME.h and NAME.c built
with gcc and the strict flags, loaded with ctypes and compared on 10,000 random in-range
poses a robot, all passed through one C call (a loop wrapper compiled with the export).

Double: the same solution sets (the listing's rows, in its order) within 1e-9 rad, each
solution's FK within 1e-9 of its target, and the nearest solution (status, joints, branch)
that of ``model.ik``. Float: every solution within 0.05 mm and 0.01 deg at the TCP (the
leg 0.01 mm). And the CLI's refusals, one line and exit 2.
"""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kinematics.analytic import ChainClass
from kinematics.c_export.generate import MARKER, export
from kinematics.c_export.prelude import Precision
from kinematics.explain import SHOULDER_SINGULAR_M
from main import main
from robot_model import IKStatus, load_robot
from tests.c_build import STRICT, compiler
from tests.robot_files import joint, offset_wrist_joints, random_arm, ur5_joints, write_robot

POSES = 10_000
SAME_RAD = 1e-9
FK_M = 1e-9
FK_RAD = 1e-9
FLOAT_M = 0.05e-3
FLOAT_LEG_M = 0.01e-3
FLOAT_RAD = np.deg2rad(0.01)
# Float's share of poses listed otherwise than double, and left unsolved by the nearest rule
# (measured worst 0.25 % and 0.02 %; see the float test and docs/c-export.md)
LISTING_DIFFERS = 0.003
NEAREST_UNSOLVED = 0.0005
STATUS = {IKStatus.OK: 0, IKStatus.NEAR_SINGULAR: 1, IKStatus.UNREACHABLE: 2,
          IKStatus.JOINT_LIMITS: 3}

# One C call per batch: the test's loop around the export's functions (same translation
# unit, so it sees real, DOF and API).
WRAPPER = """
void batch_fk(const real *q, int count, real *T);
void batch_fk(const real *q, int count, real *T)
{
    int k;
    for (k = 0; k < count; k++)
        API(fk)(&q[k * DOF], &T[16 * k]);
}
void batch_ik(const real *T, int count, int capacity, real *q, int *counts, int *left_out);
void batch_ik(const real *T, int count, int capacity, real *q, int *counts, int *left_out)
{
    int k;
    for (k = 0; k < count; k++) {
        counts[k] = API(ik)(&T[16 * k], (real (*)[DOF])&q[k * capacity * DOF], capacity);
        left_out[k] = API(ik_left_out)(&T[16 * k], capacity);
    }
}
void batch_nearest(const real *T, const real *q_now, int count, real *q, int *status,
                   int *label, real *condition);
void batch_nearest(const real *T, const real *q_now, int count, real *q, int *status,
                   int *label, real *condition)
{
    int k;
    for (k = 0; k < count; k++)
        status[k] = API(ik_nearest_detailed)(&T[16 * k], q_now, &q[k * DOF], &label[k],
                                             &condition[k]);
}
"""


class Built:
    """An export compiled and loaded, with numpy faces of the wrapper's loops."""

    def __init__(self, model, precision: Precision, library: Path, prefix: str):
        self.model = model
        self.dtype = np.float64 if precision is Precision.DOUBLE else np.float32
        self.lib = ctypes.CDLL(str(library))
        self.prefix = prefix

    def _p(self, array):
        return array.ctypes.data_as(ctypes.c_void_p)

    def fk(self, q):
        q = np.ascontiguousarray(q, self.dtype)
        out = np.empty((len(q), 4, 4), self.dtype)
        self.lib.batch_fk(self._p(q), len(q), self._p(out))
        return out

    def ik(self, targets, capacity):
        targets = np.ascontiguousarray(targets, self.dtype)
        q = np.full((len(targets), capacity, self.model.n), np.nan, self.dtype)
        counts = np.empty(len(targets), np.intc)
        left_out = np.empty(len(targets), np.intc)
        self.lib.batch_ik(self._p(targets), len(targets), capacity, self._p(q), self._p(counts),
                          self._p(left_out))
        return q, counts, left_out

    def nearest(self, targets, q_now):
        targets = np.ascontiguousarray(targets, self.dtype)
        q_now = np.ascontiguousarray(q_now, self.dtype)
        q = np.empty((len(targets), self.model.n), self.dtype)
        status, label = (np.empty(len(targets), np.intc) for _ in range(2))
        condition = np.empty(len(targets), self.dtype)
        self.lib.batch_nearest(self._p(targets), self._p(q_now), len(targets), self._p(q),
                               self._p(status), self._p(label), self._p(condition))
        return q, status, label, condition


def shipped(name):
    return lambda directory: load_robot(name, toolbox=False)


def table(joints, limits=(-180, 180)):
    return lambda directory: load_robot(write_robot(directory, "arm", joints(limits),
                                                    convention="dh",
                                                    home_deg=[0, -90, 90, 0, 90, 0]),
                                        toolbox=False)


def random_robot(kind: ChainClass, seed: int):
    """As tests/test_ik_closed_classes.py draws them: random DH table, offsets, base, tool."""
    def make(directory):
        rng = np.random.default_rng(seed)
        alpha, a, d = random_arm(rng, kind)
        n = len(alpha)
        offsets = rng.choice([0.0, 90.0, -90.0, 30.0], size=n)
        joints = [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], (-180, 180), offsets[i])
                  for i in range(n)]
        base = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
        tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
        leg = kind is ChainClass.POSITION_3R
        path = write_robot(directory, "arm", joints, convention="dh", base=base, tool=tool,
                           home_deg=[0.0] * n, kind="leg" if leg else "arm")
        return load_robot(path, toolbox=False)
    return make


ROBOTS = {
    "er50": shipped("er50"), "leg": shipped("leg"), "ur5": table(ur5_joints),
    "offset_wrist": table(offset_wrist_joints),
    **{f"random_{kind.name.lower()}": random_robot(kind, 20260 + i)
       for i, kind in enumerate(ChainClass)},
}


def build(model, directory: Path, precisions=tuple(Precision)) -> dict[Precision, Built]:
    """The export in each precision with the strict flags, the compilers run side by side
    (most of this file's time is theirs); a refusal fails saying the compiler's words."""
    running = {}
    for precision in precisions:
        made = export(model, precision)
        work = directory / precision.value
        work.mkdir()
        (work / f"{made.prefix}.h").write_text(made.header)
        (work / f"{made.prefix}.c").write_text(made.source + WRAPPER)
        library = work / f"lib{made.prefix}.so"
        command = [compiler(), *STRICT, "-O2", "-fPIC", "-shared", f"-I{work}", "-o",
                   str(library), str(work / f"{made.prefix}.c"), "-lm"]
        running[precision] = (subprocess.Popen(command, stderr=subprocess.PIPE, text=True),
                              library, made.prefix)
    built = {}
    for precision, (process, library, prefix) in running.items():
        _, errors = process.communicate(timeout=120)
        assert process.returncode == 0, errors
        built[precision] = Built(model, precision, library, prefix)
    return built


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot(request, tmp_path_factory):
    directory = tmp_path_factory.mktemp(request.param)
    model = ROBOTS[request.param](directory)
    assert model.ik_method.closed_form, model.ik_reason
    return request.param, model, build(model, directory)


def poses(model, rng, count=POSES):
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(count, model.n))
    return q, model.fk(q)


def axis_distance(model, q) -> np.ndarray:
    """How far what the first three joints place (wrist centre, foot) is from axis 1 [m]."""
    origin, direction = model._chain.first_axis()
    offset = model.placed_point(q) - origin
    return np.linalg.norm(offset - (offset @ direction)[:, None] * direction, axis=1)


def same_rows(c_rows, py_rows) -> bool:
    """The two listings of one pose hold the same solutions within SAME_RAD (any order)."""
    if len(c_rows) != len(py_rows):
        return False
    gap = np.max(np.abs(c_rows[:, None] - py_rows[None]), axis=2)
    return bool((gap.min(axis=0) <= SAME_RAD).all() and (gap.min(axis=1) <= SAME_RAD).all())


def test_double_export_matches_the_python_solver(robot):
    name, model, builds = robot
    built = builds[Precision.DOUBLE]
    rng = np.random.default_rng(21)
    q, targets = poses(model, rng)
    # FK: the model's chain
    np.testing.assert_allclose(built.fk(q), targets, atol=1e-12)
    # every solution within the ranges, as the listing has them
    py = model.ik_all_detailed(targets)
    width = py.q.shape[1]
    q_c, counts, left_out = built.ik(targets, width + 1)
    np.testing.assert_array_equal(counts, py.counts)
    np.testing.assert_array_equal(left_out, py.left_out.sum(axis=1))
    listed = np.arange(width) < py.counts[:, None]
    gap = np.where(listed[..., None], np.abs(q_c[:, :width] - py.q), 0.0).max(axis=(1, 2))
    for k in np.flatnonzero(gap > SAME_RAD):  # order may differ only between near twins
        assert same_rows(q_c[k, :counts[k]], py.q[k, :counts[k]]), (name, k, q[k])
    rows = q_c[:, :width][listed]
    err_p, err_r = model.pose_errors(rows, np.repeat(targets, py.counts, axis=0))
    assert err_p.max() <= FK_M and err_r.max() <= FK_RAD, (err_p.max(), err_r.max())
    # the nearest: one reference for the batch, as model.ik_batch takes it; some targets
    # out of reach and some beyond the ranges for the other statuses
    q_now = rng.uniform(model.limits[:, 0], model.limits[:, 1])
    far = targets[:200].copy()
    far[:, :3, 3] *= 5.0
    wide = model.fk(rng.uniform(model.limits[:, 0] - 1.5, model.limits[:, 1] + 1.5,
                                size=(300, model.n)))
    all_targets = np.concatenate([targets, far, wide])
    chosen = model.ik_batch(all_targets, q_now)
    q_n, status, label, condition = built.nearest(all_targets, q_now)
    np.testing.assert_array_equal(status, [STATUS[s] for s in chosen.status])
    solved = np.isin(status, (0, 1))
    np.testing.assert_allclose(q_n[solved], chosen.q[solved], atol=SAME_RAD, rtol=0)
    assert [built_name(built, v) for v in label[solved]] == \
        [c for c, ok in zip(chosen.configuration, solved, strict=True) if ok]
    # J^T J's eigenvalues: the condition number to ~eps * condition**2 (relative)
    conditioned = solved & (chosen.condition_number < 1e4)
    np.testing.assert_allclose(condition[conditioned], chosen.condition_number[conditioned],
                               rtol=1e-6)
    assert np.isnan(q_n[~solved]).all()
    # a few through model.ik itself, each with a reference of its own
    for k in range(0, len(all_targets), len(all_targets) // 12):
        ref = rng.uniform(model.limits[:, 0], model.limits[:, 1])
        one = model.ik(all_targets[k], ref)
        q_one, status_one, _, _ = built.nearest(all_targets[k:k + 1], ref)
        assert status_one[0] == STATUS[one.status], (name, k, one.message)
        if one.q is not None:
            np.testing.assert_allclose(q_one[0], one.q, atol=SAME_RAD, rtol=0)


def built_name(built, label) -> str:
    function = getattr(built.lib, f"{built.prefix}_configuration_name")
    function.restype = ctypes.c_char_p
    return function(int(label)).decode()


def test_float_export_reaches_the_target(robot):
    name, model, builds = robot
    built = builds[Precision.FLOAT]
    rng = np.random.default_rng(22)
    q, targets = poses(model, rng)
    py = model.ik_all(targets)
    q_c, counts, _ = built.ik(targets, py.shape[1] + 1)
    listed = np.arange(q_c.shape[1]) < counts[:, None]
    err_p, err_r = model.pose_errors(q_c[listed].astype(float),
                                     np.repeat(targets, counts, axis=0))
    # the shoulder singularity too (the wrist centre within 5 cm of axis 1), where the
    # ER50's position solve once took a difference of two squares of the reach (0.14 mm)
    near_axis = np.repeat(axis_distance(model, q) < SHOULDER_SINGULAR_M, counts)
    limit_m = FLOAT_LEG_M if name == "leg" else FLOAT_M  # the issue: the shipped leg
    print(f"{name} float: TCP error max {err_p.max() * 1e3:.2e} mm "
          f"{np.rad2deg(err_r.max()):.2e} deg; near axis 1 "
          f"{err_p[near_axis].max(initial=0) * 1e3:.2e} mm ({near_axis.sum()} rows)")
    assert err_p.max() <= limit_m and err_r.max() <= FLOAT_RAD
    # The same listing but where float cannot tell twins from one solution: two solutions
    # within 1e-3 rad (ranges.c's float DUPLICATE_RAD), a double root's split, or a wrist
    # within ~0.03 deg of singular (1 - cos = float's epsilon), where float finds a different
    # representative of the self-motion (measured: at most 25 of 10,000, the offset wrist).
    differs = np.mean(counts != np.sum(~np.isnan(py[:, :, 0]), axis=1))
    q_now = model.home
    q_n, status, _, _ = built.nearest(targets, q_now)
    solved = np.isin(status, (0, 1))
    print(f"{name} float: listing differs {differs:.2%}, nearest unsolved {1 - solved.mean():.2%}")
    assert differs <= LISTING_DIFFERS, (name, differs)
    # Unsolved: only that wrist (at most 2 of 10,000, the random reversed arm)
    assert 1.0 - solved.mean() <= NEAREST_UNSOLVED, (name, solved.mean())
    err_p, err_r = model.pose_errors(q_n[solved].astype(float), targets[solved])
    assert err_p.max() <= limit_m and err_r.max() <= FLOAT_RAD


def test_a_capped_listing_says_how_many_it_left_out(tmp_path):
    """UR5 with +-360 deg ranges: up to 8 * 3**6 solutions a pose, the listing stops at its
    cap with each configuration's nearest equivalent first, as the Python listing does."""
    model = table(ur5_joints, (-360, 360))(tmp_path)
    built = build(model, tmp_path, (Precision.DOUBLE,))[Precision.DOUBLE]
    _, targets = poses(model, np.random.default_rng(23), 100)
    py = model.ik_all_detailed(targets)
    for cap in (512, 20):
        q_c, counts, left_out = built.ik(targets, cap)
        total = py.counts + py.left_out.sum(axis=1)
        np.testing.assert_array_equal(counts, np.minimum(total, cap))
        np.testing.assert_array_equal(left_out, total - counts)
        listed = np.arange(cap) < counts[:, None]
        gap = np.where(listed[..., None], np.abs(q_c - py.q[:, :cap]), 0.0)
        assert gap.max() <= SAME_RAD


class Ran:
    def __init__(self, code, captured):
        self.returncode, self.stdout, self.stderr = code, captured.out, captured.err


def run_cli(capsys, *args) -> Ran:
    """``main.py export-c ARGS`` in this process (the command's own code path; a child
    process would spend a second on imports)."""
    code = main(["export-c", *args])
    return Ran(code, capsys.readouterr())


def test_cli_writes_both_files_and_replaces_only_its_own(tmp_path, capsys):
    done = run_cli(capsys, "--robot", "leg", "--out", str(tmp_path), "--precision", "float",
                   "--prefix", "leg_f")
    assert done.returncode == 0, done.stderr
    header, source = tmp_path / "leg_f.h", tmp_path / "leg_f.c"
    assert header.read_text().startswith(MARKER) and source.read_text().startswith(MARKER)
    assert "typedef float real;" in source.read_text()
    assert "#define leg_f_DOF 3" in header.read_text()
    again = run_cli(capsys, "--robot", "leg", "--out", str(tmp_path), "--prefix", "leg_f")
    assert again.returncode == 0, again.stderr  # ours: replaced
    assert "typedef double real;" in source.read_text()
    header.write_text("/* my own header */\n")
    refused = run_cli(capsys, "--robot", "leg", "--out", str(tmp_path), "--prefix", "leg_f")
    assert refused.returncode == 2
    assert "not generated by export-c" in refused.stderr
    assert header.read_text() == "/* my own header */\n"


@pytest.mark.parametrize("args, words", [
    (("--robot", "panda"), "redundant"),
    (("--prefix", "2fast"), "C identifier"),
    (("--precision", "half"), "invalid choice"),
])
def test_cli_refuses_in_one_line(tmp_path, capsys, args, words):
    done = run_cli(capsys, "--out", str(tmp_path), *args)
    assert done.returncode == 2, done.stderr
    assert words in done.stderr and done.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_a_numeric_robot_and_a_missing_directory(tmp_path, capsys):
    joints = [joint(f"joint_{i + 1}", 0.3, 30.0 * i, 0.1 * i) for i in range(6)]
    path = write_robot(tmp_path, "odd", joints)
    done = run_cli(capsys, "--robot", str(path), "--out", str(tmp_path))
    assert done.returncode == 2 and "numeric" in done.stderr, done.stderr
    missing = run_cli(capsys, "--robot", "er50", "--out", str(tmp_path / "no"))
    assert missing.returncode == 2 and "not a directory" in missing.stderr


def test_clang_builds_every_export_cleanly(robot, tmp_path):
    """The issue's flags clean with clang too (gcc builds them above)."""
    _, model, _ = robot
    for precision in Precision:
        made = export(model, precision)
        (tmp_path / f"{made.prefix}.h").write_text(made.header)
        source = tmp_path / f"{made.prefix}_{precision.value}.c"
        source.write_text(made.source)
        done = subprocess.run([compiler("clang"), *STRICT, "-O2", f"-I{tmp_path}",
                               "-fsyntax-only", str(source)],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr


def test_a_reference_of_any_finite_size_and_a_non_rigid_target_answer_as_python(robot):
    """A glitched encoder's 1e30 as q_current (seen: an int overflow, undefined behaviour)
    gets model.ik's status; a T whose rotation is no rotation (seen: OK with joints that
    do not reach it, for a class whose solver checks no FK) is unreachable, as model.ik."""
    name, model, builds = robot
    built = builds[Precision.DOUBLE]
    rng = np.random.default_rng(7)
    _, targets = poses(model, rng, 20)
    for q_now in (np.full(model.n, 1e30), np.full(model.n, -3e12)):
        _, status, _, _ = built.nearest(targets, q_now)
        expected = [STATUS[model.ik(t, q_now).status] for t in targets]
        assert status.tolist() == expected
    if not model.position_only:  # (a leg reads only the translation)
        skewed = targets.copy()
        skewed[:, :3, :3] *= 1.5  # scaled: no rotation
        _, status, _, _ = built.nearest(skewed, model.home)
        assert status.tolist() == [STATUS[model.ik(t, model.home).status] for t in skewed]
        assert set(status.tolist()) == {STATUS[IKStatus.UNREACHABLE]}


def test_a_header_from_another_export_stops_the_build(tmp_path):
    """The float header beside the double source (float* passed where double* is read)."""
    model = load_robot("leg", toolbox=False)
    double, single = export(model, Precision.DOUBLE), export(model, Precision.FLOAT)
    (tmp_path / "leg.h").write_text(single.header)
    (tmp_path / "leg.c").write_text(double.source)
    built = subprocess.run([compiler(), *STRICT, "-c", f"-I{tmp_path}", "-o",
                            str(tmp_path / "leg.o"), str(tmp_path / "leg.c")],
                           capture_output=True, text=True, timeout=120)
    assert built.returncode != 0
    assert "leg.h is not the header generated with this leg.c" in built.stderr
