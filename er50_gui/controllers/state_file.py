"""``--state-file``: the window's state as JSON, for supervisors and scripts.

Written atomically (:mod:`atomic_file`), so a reader never sees half a
file; refreshed by the window a few times a second and when it closes.
"""

from __future__ import annotations

import json

from atomic_file import write_text_atomically


def write_state(path, state: dict) -> None:
    write_text_atomically(path, json.dumps(state, indent=2, allow_nan=False) + "\n")
