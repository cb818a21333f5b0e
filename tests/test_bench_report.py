"""bench/bench_report.py: what ``make bench`` writes into docs/benchmarks.md (issue 20 item 8).

The sections between markers are replaced, the prose around them kept, a new
section added at the end, the file replaced atomically; a bench script's
``--markdown PATH`` writes what it printed with its command and load.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path

import pytest

from errors import OutputFileError

ROOT = Path(__file__).resolve().parent.parent
# bench/ is scripts, not a package: the module loaded from its file, sys.path left alone
_spec = importlib.util.spec_from_file_location("bench_report", ROOT / "bench" / "bench_report.py")
bench_report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_report)

DOC = """# Benchmarks

Prose before, written by hand.

<!-- bench:machine -->
old header
<!-- /bench:machine -->

## IK

What the table means, kept.

<!-- bench:ik_bench -->
| old | table |
<!-- /bench:ik_bench -->

Prose after the table, kept too.
"""


def test_a_section_is_replaced_between_its_markers_and_the_prose_kept():
    text = bench_report.replace_section(DOC, "ik_bench", "new table")
    assert "| old | table |" not in text
    assert "<!-- bench:ik_bench -->\nnew table\n<!-- /bench:ik_bench -->" in text
    for kept in ("Prose before, written by hand.", "What the table means, kept.",
                 "Prose after the table, kept too.", "old header"):
        assert kept in text
    assert text.replace("new table", "| old | table |") == DOC


def test_a_section_without_markers_is_added_at_the_end():
    text = bench_report.replace_section(DOC, "stop_bench", "stops")
    assert text.startswith(DOC.rstrip())
    assert text.endswith("<!-- bench:stop_bench -->\nstops\n<!-- /bench:stop_bench -->\n")
    assert bench_report.replace_section("", "x", "y") == "<!-- bench:x -->\ny\n<!-- /bench:x -->\n"


def test_a_start_marker_without_its_end_is_refused():
    with pytest.raises(ValueError, match="has no <!-- /bench:ik_bench -->"):
        bench_report.replace_section("<!-- bench:ik_bench -->\nno end\n", "ik_bench", "x")


def test_the_file_is_replaced_atomically(tmp_path, monkeypatch):
    path = tmp_path / "benchmarks.md"
    path.write_text(DOC, encoding="utf-8")
    inode = path.stat().st_ino
    bench_report.write_section(path, "ik_bench", "new table")
    assert "new table" in path.read_text() and path.stat().st_ino != inode  # a new file renamed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["benchmarks.md"]

    def fail(*_):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OutputFileError, match="disk full"):
        bench_report.write_section(path, "ik_bench", "never seen")
    assert "new table" in path.read_text() and "never seen" not in path.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["benchmarks.md"]


def test_begin_and_end_write_the_machine_and_the_load_before_and_after(tmp_path, monkeypatch):
    path = tmp_path / "benchmarks.md"
    path.write_text(DOC, encoding="utf-8")
    monkeypatch.setattr(os, "getloadavg", lambda: (0.5, 0.25, 0.125))
    monkeypatch.setattr(sys, "argv", ["bench_report.py", "begin", str(path)])
    assert bench_report.main() == 0
    header = bench_report.section_body(path.read_text(), "machine")
    assert bench_report.cpu_model() in header and f"{os.cpu_count()} cores" in header
    assert re.search(r"on \d{4}-\d\d-\d\d \d\d:\d\d UTC", header)
    assert "load average before the run: 0.50 / 0.25 / 0.12 (1 / 5 / 15 min)" in header
    assert bench_report.NOT_ENDED in header and "Python 3." in header
    monkeypatch.setattr(os, "getloadavg", lambda: (2.0, 1.0, 0.5))
    monkeypatch.setattr(sys, "argv", ["bench_report.py", "end", str(path)])
    assert bench_report.main() == 0
    header = bench_report.section_body(path.read_text(), "machine")
    assert bench_report.NOT_ENDED not in header
    assert header.endswith("load average after the run: 2.00 / 1.00 / 0.50 (1 / 5 / 15 min)")
    assert "before the run: 0.50" in header and "Prose after the table" in path.read_text()


def test_a_scripts_markdown_option_writes_what_it_printed(tmp_path, monkeypatch, capsys):
    path = tmp_path / "benchmarks.md"
    path.write_text(DOC, encoding="utf-8")
    seen = []

    def main():
        seen.append(list(sys.argv[1:]))
        print("| solver | median |\n|---|---|\n| closed form | 3.5 |")
        return 0

    monkeypatch.setattr(sys, "argv", ["ik_bench.py", "--targets", "20", "--markdown",
                                      str(path)])
    assert bench_report.run(main, str(ROOT / "bench" / "ik_bench.py")) == 0
    assert seen == [["--targets", "20"]]  # the script never sees --markdown
    assert "| closed form | 3.5 |" in capsys.readouterr().out  # the terminal still gets it
    body = bench_report.section_body(path.read_text(), "ik_bench")
    assert body.startswith("`python bench/ik_bench.py --targets 20` on ")
    assert re.search(r"load average [\d.]+ / [\d.]+ / [\d.]+ before, [\d.]+ / [\d.]+ / [\d.]+ "
                     r"after \(1 / 5 / 15 min\):", body)
    assert body.endswith("```text\n| solver | median |\n|---|---|\n| closed form | 3.5 |\n```")
    assert "Prose after the table, kept too." in path.read_text()


def test_without_the_option_nothing_is_written(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["path_bench.py"])
    assert bench_report.run(lambda: None, "bench/path_bench.py") == 0
    assert list(tmp_path.iterdir()) == []


def test_every_bench_script_takes_the_option_and_make_bench_writes_the_doc():
    scripts = sorted((ROOT / "bench").glob("*_bench.py"))
    assert scripts
    for script in scripts:
        assert "bench_report.run(main, __file__)" in script.read_text(), script.name
    makefile = (ROOT / "Makefile").read_text()
    assert "bench/bench_report.py begin $(BENCH_DOC)" in makefile
    assert "--markdown $(BENCH_DOC)" in makefile and "bench_report.py end" in makefile
    doc = (ROOT / "docs" / "benchmarks.md").read_text()
    names = re.search(r"BENCHES := (.*?)\nbench:", makefile, re.S).group(1).replace("\\", " ")
    for name in ["machine", *names.split()]:
        assert bench_report.section_body(doc, name) is not None, name
