"""The export's geometry table: the #if branches its constants decide against are left out
of the scan, and each kept part holds the geometry's values under its own index."""

from __future__ import annotations

import re

import numpy as np
import pytest

from kinematics.analytic import layout
from kinematics.c_export import geometry_table

MACROS = {"CHAIN_KIND": 0, "KIND_POSITION": 0, "KIND_SPHERICAL": 1, "CHAIN_VERIFY": 0}
SOURCE = """a /* G_SH in a comment */
#if CHAIN_KIND == KIND_SPHERICAL
b G_POST_INV
#elif CHAIN_KIND == KIND_POSITION && !CHAIN_VERIFY
c G_CA
#else
d G_CRM
#endif
#if OTHER_MACRO
e G_SP
#else
f G_E
#endif
#ifndef MAX_J
g
#endif
"""


def test_only_the_branches_the_constants_take_are_scanned():
    kept = geometry_table.active_text(SOURCE, MACROS).split()
    assert kept == ["a", "c", "G_CA", "e", "G_SP", "f", "G_E", "g"]
    assert geometry_table.used_parts([SOURCE], MACROS) == ["CA", "SP", "E"]


@pytest.mark.parametrize("joints", [3, 6])
def test_the_table_holds_each_kept_part_at_its_index(tmp_path, joints):
    """A part whole, but one the layout pads to six joints: the chain's joints' entries
    (CP: one point more than joints)."""
    geometry = np.arange(layout.SIZE, dtype=float)
    geometry[layout.KIND], geometry[layout.CASE], geometry[layout.VERIFY] = 0, 1, 0
    geometry[layout.NJ] = joints
    fragment = tmp_path / "f.c"
    fragment.write_text("x = g[G_A + 2] + g[G_NJ] + g[G_PRE_INV + 15] + g[G_CP];\n")
    block = geometry_table.table_block(geometry, [fragment])
    index = {name: int(i) for name, i in re.findall(r"#define G_(\w+) (\d+)", block)}
    assert index == {"NJ": 0, "A": 1, "PRE_INV": 1 + joints, "CP": 17 + joints}
    values = [float(v) for v in re.findall(r"RL\(([-0-9.e]+)\)", block)]
    assert values == [joints, *range(layout.A, layout.A + joints),
                      *range(layout.PRE_INV, layout.PRE_INV + 16),
                      *range(layout.CP, layout.CP + 3 * (joints + 1))]
    assert "#define CHAIN_CASE 1" in block and "#define CHAIN_VERIFY 0" in block
