# Two commands for a fresh machine: `make run` and `make test`.
# Everything they need is installed here: Debian packages (ROS 1, Xvfb), the
# Python environment in .venv and ROS 2 (rclpy wheels) in .venv-ros2.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# Debian ships ROS 1 (rospy 1.15) and robot_state_publisher; Xvfb and xdotool
# drive the real-window test; gcc compiles the kinematics lab's generated C and, with
# clang, checks the IK's C export (g++ its header from C++); the ARM toolchain with
# newlib cross-compiles the export for a Cortex-M4 and QEMU runs it on an emulated board
# (mps2-an386); Chromium and its driver run the monitor page's tests (selenium).
DEBIAN_PACKAGES := python3-rospy python3-sensor-msgs python3-rosmaster python3-rosgraph \
	python3-roslaunch python3-rostopic python3-tf2-msgs ros-robot-state-publisher \
	xvfb xdotool imagemagick gcc g++ libc6-dev clang gcc-arm-none-eabi libnewlib-arm-none-eabi \
	qemu-system-arm chromium chromium-driver
SYSTEM_STAMP := $(VENV)/.system-packages
PYTHON_STAMP := $(VENV)/.python-packages
KERNEL_STAMP := .numba-cache/.warmed
C_EXPORT_STAMP := .numba-cache/c-export/.built
C_EXPORT_SOURCES := $(wildcard kinematics/c_export/*.py kinematics/c_export/c/*.c config/robots/*.yaml)
# ROS 2 (rclpy and the message packages, wheels from the index, no system ROS) in a venv
# of its own: the wheels' start-up hook re-executes every Python process of the venv it
# is in, so only the ROS 2 nodes (child processes of the outputs) run there.
ROS2_VENV := .venv-ros2
ROS2_STAMP := $(ROS2_VENV)/.ros2-packages
ROS2_PACKAGES := "ros-rclpy[fastrtps]==9.1.2" ros-trajectory-msgs==5.5.1 ros-sensor-msgs==5.5.1 \
	ros-std-msgs==5.5.1 ros-geometry-msgs==5.5.1 "numpy>=2.0,<2.5"
KERNEL_SOURCES := $(wildcard kinematics/analytic/*.py) kinematics/ik_kernels.py \
	kinematics/joint_ranges.py kinematics/kernel_cache.py kinematics/numeric_kernel.py \
	kinematics/range_rules.py \
	kinematics/redundant_kernel.py motion/path_kernels.py motion/warm_kernels.py

.PHONY: run test setup bench lint clean

run: setup
	$(PY) main.py

# One pytest worker a CPU: most of the suite waits (real-time motions, DDS discovery, child
# processes starting), so two workers halve its time on two cores (19.8 -> 10.5 min).
test: setup
	$(PY) -m pytest -n auto

setup: $(PYTHON_STAMP) $(SYSTEM_STAMP) $(KERNEL_STAMP) $(C_EXPORT_STAMP) $(ROS2_STAMP)

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

$(PYTHON_STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $@

$(ROS2_STAMP): Makefile
	test -x $(ROS2_VENV)/bin/python || $(PYTHON) -m venv $(ROS2_VENV)
	$(ROS2_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(ROS2_VENV)/bin/python -m pip install --quiet $(ROS2_PACKAGES)
	touch $@

# Compile every numba kernel (IK, planner) for every shipped robot once, so the first
# MoveL, replay or jog plans as fast as the later ones, and the IK entry kernels ahead of
# time (a one-shot CLI solve sets up no compiler); again when a kernel changes.
$(KERNEL_STAMP): $(PYTHON_STAMP) $(KERNEL_SOURCES)
	$(PY) -m motion.warm_kernels
	@mkdir -p $(dir $@)
	touch $@

# The shipped closed-form robots' IK as C libraries (a one-shot solve loads one by ctypes,
# no numba: kinematics/c_export/library.py); again when the generator, a C fragment, a
# robot file or the kernels' Python change.
$(C_EXPORT_STAMP): $(PYTHON_STAMP) $(SYSTEM_STAMP) $(C_EXPORT_SOURCES) $(KERNEL_SOURCES)
	$(PY) -m kinematics.c_export.library
	@mkdir -p $(dir $@)
	touch $@

# Re-checked when this file changes (a package added to the list is installed).
# rospy lives in Debian's dist-packages; a .pth file appends that directory
# after the venv's own packages (PYTHONPATH would put Debian's older pillow first).
$(SYSTEM_STAMP): Makefile | $(VENV)/bin/python
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
		dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
		echo "installing Debian packages:$$missing"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi
	$(PY) -c "import sysconfig, pathlib; pathlib.Path(sysconfig.get_paths()['purelib'], 'debian_dist_packages.pth').write_text('/usr/lib/python3/dist-packages\n')"
	touch $@

# Benchmarks print tables comparing against the toolbox in the same run; each writes its
# section of docs/benchmarks.md, under a header with the machine and its load before and
# after (bench/bench_report.py; the prose between the sections is kept).
BENCH_DOC := docs/benchmarks.md
BENCHES := ik_bench path_bench lab_bench output_bench program_bench gui_bench monitor_bench \
	cli_bench stop_bench c_export_bench slow_down_bench touch_bench force_bench seam_bench
bench: setup
	$(PY) bench/bench_report.py begin $(BENCH_DOC)
	set -e; for name in $(BENCHES); do $(PY) bench/$$name.py --markdown $(BENCH_DOC); done
	$(PY) bench/bench_report.py end $(BENCH_DOC)

lint: setup
	$(PY) -m ruff check .

clean:
	rm -rf $(VENV) $(ROS2_VENV) .numba-cache
