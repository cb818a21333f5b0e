"""The bare-metal harness of the C export (kinematics/c_export/mcu, cortex_m.py) on its own:
start-up on QEMU's mps2-an386 (FPU on, .data copied, .bss zeroed, semihosting, exit
status), a fault that stops the board at once, and the stack bound from gcc's call graph.

The ARM toolchain and QEMU are Debian packages that make setup installs: a missing one
fails these tests (never skips them)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from kinematics.c_export import cortex_m
from tests.c_build import require_cross_tools


@pytest.fixture(scope="module", autouse=True)
def toolchain():
    require_cross_tools()


START_UP = r"""
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static int initialised = 12345; /* .data: copied from code memory at reset */
static volatile int zeroed[64]; /* .bss: zeroed at reset (the test fills it before) */
static volatile float input = 0.75f;

static unsigned long bits(float x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return (unsigned long)b;
}

int main(void)
{
    int i, sum = 0;
    for (i = 0; i < 64; i++)
        sum += zeroed[i];
    initialised += 1;
    float x = input;
    printf("data %d bss %d\n", initialised, sum);
    printf("float %08lx %08lx %08lx\n", bits(sinf(x)), bits(atan2f(x, 2.0f)), bits(sqrtf(x)));
    return 0;
}
"""


def float_of(word: str) -> float:
    return float(np.frombuffer(bytes.fromhex(word), ">f4")[0])


@pytest.mark.parametrize("optimise", ["-Os", "-O0"])
def test_board_starts_a_float_program(tmp_path, optimise):
    source = tmp_path / "start_up.c"
    source.write_text(START_UP)
    elf = cortex_m.build_board([source], [], tmp_path / "start_up.elf", optimise=optimise)
    # QEMU's RAM starts zeroed: fill zeroed[] before reset, so that only the start-up's
    # zeroing gives 0
    symbols = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
                             check=True).stdout
    address = next(line.split()[0] for line in symbols.splitlines()
                   if line.endswith(" zeroed"))
    filled = ("-device", f"loader,addr=0x{address},data=0x11111111,data-len=4")
    printed = cortex_m.run_board(elf, timeout=60, qemu_args=filled).splitlines()
    assert printed[0] == "data 12346 bss 0", printed
    words = printed[1].split()
    assert words[0] == "float"
    expected = [np.sin(0.75), np.arctan2(0.75, 2.0), np.sqrt(0.75)]
    np.testing.assert_allclose([float_of(w) for w in words[1:]], expected, rtol=2.5e-7)


def test_exit_status_and_faults_stop_the_board(tmp_path):
    source = tmp_path / "status.c"
    source.write_text("int main(void) { return 3; }\n")
    elf = cortex_m.build_board([source], [], tmp_path / "status.elf")
    with pytest.raises(cortex_m.CrossBuildError, match="stopped with 3"):
        cortex_m.run_board(elf, timeout=60)
    source = tmp_path / "fault.c"  # a read where the board has no memory: a bus fault
    source.write_text("int main(void) { return (int)*(volatile unsigned *)0xF0000000u; }\n")
    elf = cortex_m.build_board([source], [], tmp_path / "fault.elf")
    with pytest.raises(cortex_m.CrossBuildError, match="FAULT"):
        cortex_m.run_board(elf, timeout=20)  # a hang would pass the timeout instead


CALLS = """
#define KEEP __attribute__((noinline))
static KEEP int leaf(int i) { volatile int a[50]; a[i % 50] = i; return a[(i + 1) % 50]; }
static KEEP int middle(int i) { volatile int b[20]; b[i % 20] = leaf(i); return b[0]; }
static KEEP int shallow(int i) { volatile int c[4]; c[i % 4] = i; return c[1]; }
int top(int i);
int top(int i) { return middle(i) + shallow(i) + leaf(i); }
"""


def frames_of(su_file) -> dict[str, int]:
    """Function -> frame [bytes] from gcc's .su file (file:line:column:name, bytes, kind)."""
    frames = {}
    for line in su_file.read_text().splitlines():
        where, size, _ = line.split("\t")
        frames[where.rsplit(":", 1)[1]] = int(size)
    return frames


def test_stack_bound_is_the_deepest_call_chain(tmp_path):
    source = tmp_path / "calls.c"
    source.write_text(CALLS)
    size = cortex_m.object_size(source, tmp_path / "out")
    frames = frames_of(tmp_path / "out" / "calls.su")
    assert size.stack == frames["top"] + frames["middle"] + frames["leaf"], (size, frames)
    assert [name.rsplit(":", 1)[-1] for name in size.deepest_path] == ["top", "middle", "leaf"]
    assert size.data == size.bss == 0 and size.code > 0


def test_recursion_has_no_stack_bound(tmp_path):
    source = tmp_path / "recursive.c"
    source.write_text("int down(int i);\nint down(int i) { return i > 0 ? 1 + down(i - 2) "
                      ": 0; }\n")
    # gcc may turn the recursion into a loop; -O0 keeps the call
    with pytest.raises(cortex_m.CrossBuildError, match="recursion through"):
        cortex_m.object_size(source, tmp_path / "out", optimise="-O0")
