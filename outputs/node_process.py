"""Ending a ROS node's child process (ROS 1 and ROS 2 alike), bounded, by its PID."""

from __future__ import annotations

import subprocess


def end_node(node: subprocess.Popen, timeout_s: float, graceful: bool = False) -> None:
    """``graceful``: close its input first (the nodes exit at its end) and wait up to
    ``timeout_s``; then kill it if still alive, reap it (bounded) and close its pipes."""
    if graceful:
        try:
            node.stdin.close()
            node.wait(timeout=timeout_s)
        except (OSError, subprocess.TimeoutExpired):
            pass
    if node.poll() is None:
        node.kill()
    try:
        node.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pass
    for stream in (node.stdin, node.stdout):
        try:
            stream.close()
        except OSError:
            pass
