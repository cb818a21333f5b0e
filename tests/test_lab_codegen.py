"""Generated C source: it compiles with the machine's C compiler and agrees with the model."""

from __future__ import annotations

import numpy as np
import pytest
from lab_testing import derivation, model, random_configurations

from lab.codegen import c_identifier, compile_c


@pytest.mark.parametrize("name", ["leg", "er50", "puma_dh"])
def test_compiled_c_jacobian_equals_jacob0(name, tmp_path):
    m, d = model(name), derivation(name)
    source = d.c_source()
    assert f"void {source.function}(" in source.c_code
    jacobian = compile_c(source, (6, m.n), tmp_path)
    for q in random_configurations(9, m.n, 200):
        assert np.abs(jacobian(q) - m.jacobian(q)).max() <= 1e-12


def test_c_source_uses_common_subexpressions():
    code = derivation("er50").c_source().c_code
    assert "const double x0 =" in code


@pytest.mark.parametrize(("text", "expected"), [
    ("ER50-C20", "er50_c20"), ("Puma 560 (DH)", "puma_560_dh"), ("6axis", "robot_6axis")])
def test_c_identifier(text, expected):
    assert c_identifier(text) == expected
