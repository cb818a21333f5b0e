"""The C export on a microcontroller: cross-compiled for a Cortex-M, measured, and run on
QEMU's emulated mps2-an386 board (a Cortex-M4 with a single-precision FPU).

* :func:`object_size`: ``.text``/``.data``/``.bss`` of the solver's own object file and its
  worst-case stack (``-fstack-usage`` frames summed along the deepest path of gcc's call
  graph, ``-fcallgraph-info``); the math library's functions are outside that object and
  so outside that number (the board run measures them too, see ``stack`` below).
* :func:`vectors_header`: test vectors for the board (poses, configurations) as C.
* :func:`build_board` and :func:`run_board`: a bare-metal program linked with newlib's
  semihosting (``mcu/``: linker script, start-up, the runner) and its run under QEMU, with
  ``-icount shift=0`` so that SysTick's ticks count executed instructions.

Debian's ``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and ``qemu-system-arm`` (make
setup installs them).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import ControllerError

MCU_DIR = Path(__file__).resolve().parent / "mcu"
CC = "arm-none-eabi-gcc"
QEMU = "qemu-system-arm"
BOARD = "mps2-an386"

CORTEX_M4F = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
CORTEX_M0 = ("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft")
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wdouble-promotion", "-pedantic",
          "-Werror")


class CrossBuildError(ControllerError):
    """The cross-compiler, the linker or the board refused or is missing; the message
    says its words."""


def tool(name: str) -> str:
    """The tool's path; a missing one raises (make setup installs them)."""
    path = shutil.which(name)
    if path is None:
        raise CrossBuildError(f"{name} is not installed (make setup installs it)")
    return path


def _run(command: list[str], timeout: float) -> subprocess.CompletedProcess:
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise CrossBuildError(f"{' '.join(command[:1])} failed ({done.returncode}): "
                              f"{(done.stderr.strip() or done.stdout.strip())[-2000:]}")
    return done


@dataclass(frozen=True)
class ObjectSize:
    """One object file's sections [bytes] and its deepest stack [bytes]."""
    text: int  # code and read-only data (the robot's constants): what flash holds
    data: int
    bss: int
    code: int  # the .text sections alone (instructions)
    stack: int  # the deepest chain of frames from any public function
    deepest_path: tuple[str, ...]


def object_size(c_file: Path, out_dir: Path, cpu: tuple[str, ...] = CORTEX_M4F,
                optimise: str = "-Os") -> ObjectSize:
    """``c_file`` compiled (``-c``, the strict flags) for ``cpu``: its sizes and stack."""
    out_dir.mkdir(parents=True, exist_ok=True)
    obj = out_dir / (c_file.stem + ".o")
    _run([tool(CC), *cpu, optimise, *STRICT, "-fstack-usage", "-fcallgraph-info=su",
          "-c", str(c_file), "-o", str(obj)], timeout=120)
    sections = _sections(obj)
    text = sum(size for name, size in sections.items()
               if name.startswith((".text", ".rodata")))
    code = sum(size for name, size in sections.items() if name.startswith(".text"))
    data = sum(size for name, size in sections.items() if name.startswith(".data"))
    bss = sum(size for name, size in sections.items() if name.startswith(".bss"))
    stack, path = deepest_stack(obj.with_suffix(".ci"))
    return ObjectSize(text, data, bss, code, stack, path)


def _sections(obj: Path) -> dict[str, int]:
    listing = _run([tool("arm-none-eabi-size"), "-A", str(obj)], timeout=30).stdout
    sizes: dict[str, int] = {}
    for line in listing.splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[0].startswith(".") and fields[1].isdigit():
            sizes[fields[0]] = sizes.get(fields[0], 0) + int(fields[1])
    return sizes


_NODE = re.compile(r'node:\s*\{\s*title:\s*"([^"]+)"\s*label:\s*"([^"]*)"')
_EDGE = re.compile(r'edge:\s*\{\s*sourcename:\s*"([^"]+)"\s*targetname:\s*"([^"]+)"')
_FRAME = re.compile(r"\\n(\d+) bytes \((static|dynamic|dynamic,bounded)\)")


def deepest_stack(callgraph: Path) -> tuple[int, tuple[str, ...]]:
    """The largest sum of frames along a call path of gcc's ``.ci`` call graph and the
    path. Functions outside the object (the math library) count nothing here; a dynamic
    frame or recursion raises: then no bound exists."""
    text = callgraph.read_text()
    frames: dict[str, int] = {}
    for title, label in _NODE.findall(text):
        found = _FRAME.search(label)
        if found is None:  # an external function: no frame known in this object
            continue
        if found.group(2) == "dynamic":
            raise CrossBuildError(f"{title} has a dynamic stack frame: no bound")
        frames[title] = int(found.group(1))
    calls: dict[str, list[str]] = {}
    for source, target in _EDGE.findall(text):
        calls.setdefault(source, []).append(target)
    best: dict[str, tuple[int, tuple[str, ...]]] = {}

    def depth(name: str, visiting: tuple[str, ...]) -> tuple[int, tuple[str, ...]]:
        if name in visiting:
            raise CrossBuildError(f"recursion through {name}: no stack bound")
        if name not in best:
            below = [depth(t, visiting + (name,)) for t in calls.get(name, ())]
            deepest = max(below, default=(0, ()))
            best[name] = (frames.get(name, 0) + deepest[0], (name,) + deepest[1])
        return best[name]

    return max((depth(name, ()) for name in frames), default=(0, ()))


# ------------------------------------------------------------------ the board


def c_literal(value: float, precision: str) -> str:
    """A literal exact in ``precision`` ("float": 9 significant digits, an exponent and an
    f, so that 0 is ``0.00000000e+00f``, not the integer ``0f``)."""
    if precision == "float":
        return f"{float(np.float32(value)):.8e}f"
    return f"{float(value)!r}"


def vectors_header(export_header: str, prefix: str, dof: int, max_solutions: int,
                   targets, currents, configurations, precision: str) -> str:
    """``vectors.h`` for ``mcu/vectors_main.c``: the export's names and the inputs.
    targets (P, 4, 4) world -> TCP [m], currents (P, dof) and configurations (C, dof) [rad];
    each is rounded to ``precision`` once here, as the board reads it."""
    def table(name: str, rows, width: int) -> str:
        rows = np.asarray(rows, float).reshape(len(rows), width)
        body = ",\n".join("    {" + ", ".join(c_literal(v, precision) for v in row) + "}"
                          for row in rows)
        return f"static const vreal {name}[{len(rows)}][{width}] = {{\n{body}\n}};\n"

    targets = np.asarray(targets, float)
    configurations = np.asarray(configurations, float)
    return "\n".join([
        "/* Test vectors for the board, written by kinematics/c_export/cortex_m.py. */",
        f'#include "{export_header}"',
        f"typedef {precision} vreal;",
        f"#define V_REAL_BYTES {4 if precision == 'float' else 8}",
        f"#define V_DOF {dof}",
        f"#define V_MAX {max_solutions}",
        f"#define V_FK {prefix}_fk",
        f"#define V_IK {prefix}_ik",
        f"#define V_IK_NEAREST {prefix}_ik_nearest",
        f"#define V_POSES {len(targets)}",
        f"#define V_CONFIGS {len(configurations)}",
        table("V_TARGETS", targets.reshape(len(targets), 16), 16),
        table("V_CURRENT", currents, dof),
        table("V_Q", configurations, dof),
    ])


def rounded(values, precision: str) -> np.ndarray:
    """``values`` as the board holds them: rounded once to ``precision``, back in double."""
    values = np.asarray(values, float)
    return values.astype(np.float32).astype(float) if precision == "float" else values


def random_vectors(model, rng, poses: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets (FK of random in-range configurations, in double: rounded to float they
    are rigid transforms no more, which the host's double solver's FK check refuses), other
    random in-range joints to start the nearest rule from, and random configurations for
    FK; the joints rounded to float as the board holds them."""
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    q = rng.uniform(lower, upper, size=(poses, model.n))
    targets = model.fk(q)
    currents = rounded(rng.uniform(lower, upper, size=(poses, model.n)), "float")
    configurations = rounded(rng.uniform(lower, upper, size=(poses, model.n)), "float")
    return targets, currents, configurations


def run_vectors(dof: int, prefix: str, directory: Path, targets, currents, configurations,
                room: int, timeout: float = 300.0, optimise: str = "-Os") -> BoardResults:
    """``directory/PREFIX.c`` (a float export) with ``mcu/vectors_main.c`` on the board:
    ``room`` solutions kept a pose (a list longer than that is cut)."""
    directory = Path(directory)
    (directory / "vectors.h").write_text(vectors_header(
        f"{prefix}.h", prefix, dof, room, targets, currents, configurations, "float"))
    elf = build_board([directory / f"{prefix}.c", MCU_DIR / "vectors_main.c"], [directory],
                      directory / "vectors.elf", optimise=optimise)
    return parse_results(run_board(elf, timeout=timeout), dof)


def build_board(sources: list[Path], include_dirs: list[Path], elf: Path,
                cpu: tuple[str, ...] = CORTEX_M4F, optimise: str = "-Os",
                warnings: tuple[str, ...] = STRICT) -> Path:
    """A bare-metal program for the board: ``sources`` with ``mcu/startup.c``, linked by
    ``mcu/mps2_an386.ld`` with newlib's semihosting."""
    includes = [f"-I{d}" for d in include_dirs]
    _run([tool(CC), *cpu, optimise, *warnings, *includes,
          "-T", str(MCU_DIR / "mps2_an386.ld"), "--specs=rdimon.specs", "-nostartfiles",
          str(MCU_DIR / "startup.c"), *map(str, sources), "-lm", "-o", str(elf)], timeout=180)
    return elf


def run_board(elf: Path, timeout: float = 120.0, qemu_args: tuple[str, ...] = ()) -> str:
    """``elf`` on QEMU's mps2-an386 with semihosting; its standard output. With
    ``-icount shift=0`` virtual time advances 1 ns an instruction (SysTick counts them);
    a fault, a non-zero exit or a hang past ``timeout`` [s] raises. ``qemu_args``: more
    options (e.g. ``-device loader`` to fill memory before reset)."""
    try:
        done = subprocess.run(
            [tool(QEMU), "-M", BOARD, "-nographic", "-monitor", "none", "-semihosting",
             "-icount", "shift=0,align=off,sleep=off", *qemu_args, "-kernel", str(elf)],
            capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as timed_out:
        raise CrossBuildError(f"{elf.name} ran past {timeout:.0f} s on the board "
                              f"(printed: {str(timed_out.stdout)[-300:]!r})") from None
    if done.returncode != 0 or "FAULT" in done.stdout:
        raise CrossBuildError(f"{elf.name} stopped with {done.returncode} on the board: "
                              f"{(done.stdout + done.stderr)[-500:]}")
    return done.stdout


# ---------------------------------------------------- the runner's printed results


@dataclass(frozen=True)
class BoardResults:
    """What ``mcu/vectors_main.c`` printed, decoded (values in double, [rad], [m])."""
    ik: list[np.ndarray]  # per pose: (count, dof)
    ik_counts: np.ndarray  # (P,) as returned (may exceed the rows kept)
    nearest: np.ndarray  # (P, dof)
    nearest_status: np.ndarray  # (P,)
    fk: np.ndarray  # (C, 4, 4)
    ik_instructions: np.ndarray  # (P,) per call, +- one tick (see instructions_per_tick)
    nearest_instructions: np.ndarray
    fk_instructions: np.ndarray
    instructions_per_tick: float
    stack: int  # deepest stack of any call [bytes], math library included


def _reals(words: list[str]) -> np.ndarray:
    dtype = ">f4" if all(len(w) == 8 for w in words) else ">f8"
    return np.array([np.frombuffer(bytes.fromhex(w), dtype=dtype)[0] for w in words], float)


def parse_results(output: str, dof: int) -> BoardResults:
    lines = output.splitlines()
    if "done" not in (line.strip() for line in lines):
        raise CrossBuildError(f"the board's run did not finish: {output[-300:]!r}")
    ik, counts, ik_ticks, nearest, status, nearest_ticks, fk, fk_ticks = ([] for _ in range(8))
    per_tick, stack = 1.0, 0
    for line in lines:
        words = line.split()
        if not words:
            continue
        if words[0] == "calibration":
            per_tick = int(words[1]) / max(int(words[2]), 1)
        elif words[0] == "ik":
            counts.append(int(words[2]))
            ik_ticks.append(int(words[3]))
            ik.append(_reals(words[4:]).reshape(-1, dof) if len(words) > 4
                      else np.zeros((0, dof)))
        elif words[0] == "nearest":
            status.append(int(words[2]))
            nearest_ticks.append(int(words[3]))
            nearest.append(_reals(words[4:]))
        elif words[0] == "fk":
            fk_ticks.append(int(words[2]))
            fk.append(_reals(words[3:]).reshape(4, 4))
        elif words[0] == "stack":
            stack = int(words[1])
    return BoardResults(ik, np.array(counts), np.array(nearest).reshape(-1, dof),
                        np.array(status), np.array(fk).reshape(-1, 4, 4),
                        np.array(ik_ticks) * per_tick, np.array(nearest_ticks) * per_tick,
                        np.array(fk_ticks) * per_tick, per_tick, stack)
