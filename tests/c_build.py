"""Compiling the C export in tests: the strict flags the issue names, a shared library for
ctypes, and the compiler's words when it refuses (the test fails saying them)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wdouble-promotion", "-pedantic",
          "-Werror"]


def compiler(name: str = "gcc") -> str:
    """The compiler's path; make setup installs gcc and clang (a missing one fails)."""
    path = shutil.which(name)
    assert path, f"{name} is not installed (make setup installs it)"
    return path


def compile_shared(source: str, directory: Path, name: str = "export", cc: str = "gcc",
                   extra: tuple[str, ...] = ()) -> ctypes.CDLL:
    """``source`` (one translation unit) built with the strict flags into
    ``directory/lib<name>.so`` and loaded."""
    c_file = directory / f"{name}.c"
    c_file.write_text(source)
    library = directory / f"lib{name}.so"
    built = subprocess.run([compiler(cc), *STRICT, "-O2", "-fPIC", "-shared", *extra,
                            "-o", str(library), str(c_file), "-lm"],
                           capture_output=True, text=True, timeout=120)
    assert built.returncode == 0, built.stderr
    return ctypes.CDLL(str(library))


def require_cross_tools() -> None:
    """The Cortex-M tests' tools (make setup installs them): a missing one fails."""
    import pytest

    from kinematics.c_export import cortex_m

    for name in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm"):
        try:
            cortex_m.tool(name)
        except cortex_m.CrossBuildError as missing:
            pytest.fail(str(missing))
