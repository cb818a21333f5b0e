"""FIFOs, device nodes, sockets for the file-safety tests, and a deadline for in-process reads.

Device nodes are made in the test's own directory as copies of /dev/full
(char 1, 7, as root): never a system file.
"""

from __future__ import annotations

import os
import signal
import socket
import stat
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def special_files(directory: Path):
    """A FIFO, a character device, a socket and a directory, each where a file could be."""
    made = {"FIFO": directory / "fifo", "device": directory / "full",
            "socket": directory / "socket", "directory": directory / "dir"}
    os.mkfifo(made["FIFO"])
    os.mknod(made["device"], stat.S_IFCHR | 0o666, os.makedev(1, 7))
    made["directory"].mkdir()
    with socket.socket(socket.AF_UNIX) as server:
        server.bind(str(made["socket"]))
        yield made


def snapshot(*paths) -> dict:
    """What must not change: inode, type and mode, modification time, device, size (lstat)."""
    return {p: (s.st_ino, s.st_mode, s.st_mtime_ns, s.st_rdev, s.st_size)
            for p in paths for s in [os.lstat(p)]}


@contextmanager
def deadline(seconds: float):
    """Fail instead of hanging: a blocked open() of a FIFO is interrupted by SIGALRM."""
    def expire(signum, frame):
        raise TimeoutError(f"blocked for more than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
