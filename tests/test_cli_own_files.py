"""An output option never writes over a file the command reads (issue: `run P.weld --export
P.weld` replaced the program with a CSV, exit 0, no backup; `convert S.csv --out S.csv` and
`replay S.csv --export S.csv` replaced the seam). Refused in one line, exit 2, the file as it
was, a link to it too."""

from __future__ import annotations

import os

import pytest
from cli_run import run_main

SEAM = ("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
        "1400, -100, 600, 180, 0, 180\n1400, 100, 600, 180, 0, 180\n")
PROGRAM = "movej p=[1400, 0, 600, 180, 0, 180]\n"


def _cases(tmp_path):
    seam, program = tmp_path / "seam.csv", tmp_path / "p.weld"
    seam.write_text(SEAM)
    program.write_text(PROGRAM)
    link = tmp_path / "link.weld"
    os.symlink(program, link)
    return seam, program, link


@pytest.mark.parametrize("argv, input_name, what", [
    (["run", "{program}", "--export", "{program}"], "program", "--export"),
    (["run", "{program}", "--plot", "{program}"], "program", "--plot"),
    (["run", "{program}", "--export", "{link}"], "program", "--export"),
    (["run", "{program}", "--output", "none", "--realtime", "--trace", "{program}"], "program",
     "--trace"),
    (["convert", "{seam}", "--out", "{seam}"], "seam", "--out"),
    (["replay", "{seam}", "--speed", "50", "--export", "{seam}"], "seam", "--export"),
    (["replay", "{seam}", "--speed", "50", "--record", "{seam}"], "seam", "--record"),
])
def test_an_output_naming_an_input_is_refused_and_the_input_kept(tmp_path, argv, input_name,
                                                                 what):
    seam, program, link = _cases(tmp_path)
    paths = {"seam": seam, "program": program, "link": link}
    before = {name: path.read_text() for name, path in paths.items()}
    run = run_main(*[a.format(**paths) for a in argv])
    run.assert_refused(what, "is the file", "it reads")
    assert {name: path.read_text() for name, path in paths.items()} == before
    assert link.is_symlink()
