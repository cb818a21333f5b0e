"""The C export on a microcontroller: the float build's size and stack for a Cortex-M4F and
a Cortex-M0, and instructions a call on QEMU's emulated Cortex-M4 (mps2-an386).

Sizes are of the solver's own object file (``arm-none-eabi-gcc -c``, ``-Os`` by default):
text is code and read-only data (the robot's constants: what flash holds), code the
instructions alone. Stack: the deepest chain of ``-fstack-usage`` frames along gcc's call
graph (the object only), and the deepest stack the board saw below the caller over every
call (the math library's frames included). Instructions: SysTick under ``-icount shift=0``
(one instruction a nanosecond of virtual time, 40 a tick at the board's 25 MHz), per call
over seeded random in-range poses: +- 40 for each call, exact on average. QEMU models no
pipeline or flash wait states: cycles on a real part are more than the instructions.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from kinematics.c_export import cortex_m, generate  # noqa: E402
from kinematics.c_export.prelude import Precision  # noqa: E402
from robot_model import load_robot  # noqa: E402
from tests.robot_files import ur5_joints, write_robot  # noqa: E402

CPUS = {"Cortex-M4F": cortex_m.CORTEX_M4F, "Cortex-M0": cortex_m.CORTEX_M0}
# Besides the shipped robots: "ur5", the UR5's DH table (tests/robot_files.py, +-180 deg), a
# three-parallel arm.
TABLES = {"ur5": ur5_joints}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", action="append",
                        help="a shipped name, ur5 or a robot file (repeatable; default er50, "
                             "leg, ur5)")
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--optimise", default="-Os", choices=["-Os", "-O2", "-O3"])
    args = parser.parse_args()
    robots = args.robot or ["er50", "leg", "ur5"]
    rng = np.random.default_rng(21)

    print(f"arm-none-eabi-gcc {args.optimise}, float build; board runs: {args.poses} random "
          f"in-range poses a robot on qemu-system-arm -M {cortex_m.BOARD} -icount shift=0")
    print(f"{'robot':<8} {'cpu':<11} {'text B':>7} {'code B':>7} {'data':>5} {'bss':>4} "
          f"{'stack B':>8}   {'ik instr':>9} {'(max)':>7} {'nearest':>8} {'fk':>6} "
          f"{'board stack B':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in robots:
            if name in TABLES:
                name = write_robot(Path(tmp), name, TABLES[name](), convention="dh")
            model = load_robot(name, toolbox=False)
            made = generate.export(model, Precision.FLOAT)
            directory = Path(tmp) / made.prefix
            directory.mkdir()
            generate.write_export(made, directory)
            source = directory / f"{made.prefix}.c"
            for cpu, flags in CPUS.items():
                size = cortex_m.object_size(source, directory / cpu, flags, args.optimise)
                row = (f"{model.name:<8} {cpu:<11} {size.text:7d} {size.code:7d} "
                       f"{size.data:5d} {size.bss:4d} {size.stack:8d}")
                if flags is cortex_m.CORTEX_M4F:
                    targets, currents, configurations = cortex_m.random_vectors(
                        model, rng, args.poses)
                    room = max(len(model.ik_all(t)) for t in targets) + 8
                    board = cortex_m.run_vectors(model.n, made.prefix, directory, targets,
                                                 currents, configurations, room,
                                                 optimise=args.optimise)
                    row += (f"   {board.ik_instructions.mean():9.0f} "
                            f"{board.ik_instructions.max():7.0f} "
                            f"{board.nearest_instructions.mean():8.0f} "
                            f"{board.fk_instructions.mean():6.0f} {board.stack:13d}")
                print(row)
                path = " -> ".join(n.rsplit(":", 1)[-1] for n in size.deepest_path)
                print(f"{'':<8} deepest: {path}")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
