"""The export's header from C++ (issue 21: a ros2_control hardware interface is C++): it
declares the functions with C linkage, so a C++ translation unit that includes it links
against the C object (without the guard g++ looks for mangled names and the link fails),
and the solver called from there gives the Python solver's answer.

g++ is a Debian package that make setup installs: a missing one fails this test."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from kinematics.c_export import generate
from kinematics.c_export.prelude import Precision
from kinematics.ik_result import IKStatus
from robot_model import load_robot
from tests.c_build import STRICT, compiler

CXX_FLAGS = ["-std=c++11", "-Wall", "-Wextra", "-Wconversion", "-pedantic", "-Werror"]
# Joints the program solves for (in the leg's ranges), and the tolerance [rad] of its
# nearest solution against model.ik: double 1e-9, float its rounding of the angles.
Q = (0.3, 0.5, -1.1)
SAME_RAD = {Precision.DOUBLE: 1e-9, Precision.FLOAT: 1e-4}

PROGRAM = r"""
#include "leg.h"
#include <cstdio>

int main()
{
    typedef %(real)s real;
    const real q[leg_DOF] = {%(q)s};
    real T[16], q_out[leg_DOF];
    int label = -1;
    real condition = 0;
    leg_fk(q, T);
    int status = leg_ik_nearest_detailed(T, q, q_out, &label, &condition);
    std::printf("%%s|%%s", leg_status_name(status), leg_configuration_name(label));
    for (int j = 0; j < leg_DOF; j++)
        std::printf("|%%.17g", static_cast<double>(q_out[j]));
    std::printf("\n");
    return 0;
}
"""


@pytest.mark.parametrize("precision", list(Precision))
def test_a_cpp_program_links_the_export_and_solves(tmp_path, precision):
    model = load_robot("leg", toolbox=False)
    made = generate.export(model, precision)
    generate.write_export(made, tmp_path)
    obj = tmp_path / "leg.o"
    run(compiler("gcc"), *STRICT, "-O2", "-c", str(tmp_path / "leg.c"), "-o", str(obj))
    source = tmp_path / "main.cpp"
    suffix = "f" if precision is Precision.FLOAT else ""  # (a double in braces narrows)
    source.write_text(PROGRAM % {"real": precision.value,
                                 "q": ", ".join(f"{v!r}{suffix}" for v in Q)})
    program = tmp_path / "main"
    run(compiler("g++"), *CXX_FLAGS, f"-I{tmp_path}", str(source), str(obj), "-lm",
        "-o", str(program))
    status, configuration, *q_out = run(str(program)).strip().split("|")

    q = np.array(Q)
    expected = model.ik(model.fk(q), q)
    assert expected.status is IKStatus.OK
    assert status == expected.status.value
    assert configuration == expected.solutions[expected.best].configuration
    np.testing.assert_allclose([float(v) for v in q_out], expected.q,
                               atol=SAME_RAD[precision], rtol=0)


def run(*command: str) -> str:
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{command[0]}: {done.stderr or done.stdout}"
    return done.stdout
