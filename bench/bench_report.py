"""What the benchmarks print, written into docs/benchmarks.md with the machine and its load.

Every bench script takes ``--markdown PATH`` (taken off before its own options are
parsed): what it prints goes to the terminal as before and, when it ends, into
its section of PATH, between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->``
(NAME: the script's name, ``ik_bench``), with the command, the date and the load
average before and after it ran. ``make bench`` runs

    python bench/bench_report.py begin docs/benchmarks.md   # date, CPU, cores, Python, load
    python bench/ik_bench.py --markdown docs/benchmarks.md  # ... every script
    python bench/bench_report.py end docs/benchmarks.md     # the load average after

Everything outside the markers (the prose that explains the tables) is kept; a
section whose markers are not in the file yet is added at its end. The file is
replaced atomically (:mod:`atomic_file`): an interrupted run leaves the old one.
"""

from __future__ import annotations

import io
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from atomic_file import write_text_atomically  # noqa: E402

HEADER = "machine"
AFTER = "- load average after the run: "
NOT_ENDED = "(the run has not ended)"


def start_marker(name: str) -> str:
    return f"<!-- bench:{name} -->"


def end_marker(name: str) -> str:
    return f"<!-- /bench:{name} -->"


def replace_section(text: str, name: str, body: str) -> str:
    """``text`` with the section ``name`` holding ``body``: between its markers, or added at
    the end when they are not there. Everything else is kept as it is."""
    start, end = start_marker(name), end_marker(name)
    block = f"{start}\n{body.strip()}\n{end}"
    begin = text.find(start)
    if begin < 0:
        return f"{text.rstrip()}\n\n{block}\n" if text.strip() else f"{block}\n"
    finish = text.find(end, begin)
    if finish < 0:
        raise ValueError(f"{start} has no {end} after it")
    return text[:begin] + block + text[finish + len(end):]


def section_body(text: str, name: str) -> str | None:
    """What the section ``name`` holds, None when the file has no such section."""
    begin = text.find(start_marker(name))
    if begin < 0:
        return None
    begin += len(start_marker(name))
    finish = text.find(end_marker(name), begin)
    return None if finish < 0 else text[begin:finish].strip()


def write_section(path, name: str, body: str) -> None:
    path = Path(path)
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    write_text_atomically(path, replace_section(text, name, body))


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (the machine's type where there is none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average(minutes: bool = True) -> str:
    """The load average over 1, 5 and 15 minutes: ``0.52 / 0.61 / 0.70 (1 / 5 / 15 min)``."""
    text = " / ".join(f"{value:.2f}" for value in os.getloadavg())
    return f"{text} (1 / 5 / 15 min)" if minutes else text


def now() -> str:
    return time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())


def header_body() -> str:
    return "\n".join([
        f"Written by `make bench` on {now()}:",
        "",
        f"- CPU: {cpu_model()}, {os.cpu_count()} cores ({platform.machine()})",
        f"- Python {platform.python_version()}, {platform.platform(terse=True)}",
        f"- load average before the run: {load_average()}",
        AFTER + NOT_ENDED])


def end_header(body: str) -> str:
    """The header with the load average after the run in place of its placeholder."""
    lines = [line for line in body.splitlines() if not line.startswith(AFTER)]
    return "\n".join([*lines, AFTER + load_average()])


def script_body(command: str, started: str, load_before: str, load_after: str,
                output: str) -> str:
    fence = "```"
    while fence in output:
        fence += "`"
    return (f"`{command}` on {started}, load average {load_before} before, {load_after} "
            f"after (1 / 5 / 15 min):\n\n{fence}text\n{output.rstrip()}\n{fence}")


class _Tee(io.TextIOBase):
    """The terminal's stream, and a copy of everything written to it."""

    def __init__(self, stream):
        self._stream = stream
        self.copy = io.StringIO()

    def write(self, text):
        self.copy.write(text)
        return self._stream.write(text)

    def flush(self):
        self._stream.flush()


def markdown_path(argv: list[str]) -> tuple[str | None, list[str]]:
    """``--markdown PATH`` (or ``--markdown=PATH``) out of ``argv``: (PATH, the rest)."""
    rest, path, words = [], None, iter(argv)
    for word in words:
        if word == "--markdown":
            path = next(words, None)
            if path is None:
                raise SystemExit("--markdown needs a PATH")
        elif word.startswith("--markdown="):
            path = word.split("=", 1)[1]
        else:
            rest.append(word)
    return path, rest


def run(main, script: str) -> int:
    """Run a bench script's ``main``; with ``--markdown PATH`` also write what it printed as
    its section of PATH. The exit code ``main`` returns (None: 0)."""
    path, rest = markdown_path(sys.argv[1:])
    sys.argv = [sys.argv[0], *rest]
    if path is None:
        return main() or 0
    name = Path(script).stem
    command = " ".join(["python", f"bench/{Path(script).name}", *rest])
    started, before = now(), load_average(minutes=False)
    tee = _Tee(sys.stdout)
    sys.stdout = tee
    try:
        code = main() or 0
    finally:
        sys.stdout = tee._stream
    write_section(path, name, script_body(command, started, before,
                                          load_average(minutes=False), tee.copy.getvalue()))
    print(f"wrote the {name} section of {path}", file=sys.stderr)
    return code


def main() -> int:
    if len(sys.argv) != 3 or sys.argv[1] not in ("begin", "end"):
        print("usage: python bench/bench_report.py begin|end docs/benchmarks.md", file=sys.stderr)
        return 2
    action, path = sys.argv[1], Path(sys.argv[2])
    if action == "begin":
        write_section(path, HEADER, header_body())
        return 0
    body = section_body(path.read_text(encoding="utf-8"), HEADER)
    if body is None:
        print(f"{path} has no {start_marker(HEADER)} section: run 'begin' first",
              file=sys.stderr)
        return 2
    write_section(path, HEADER, end_header(body))
    return 0


if __name__ == "__main__":
    sys.exit(main())
