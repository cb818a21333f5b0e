"""The tool and work object in force: what the TCP is shown in and jogged in.

As a pendant's program pointer selects its tooldata and wobjdata, the active frames are
those in force at the open program's current line (its ``tool`` and ``wobj`` lines and the
cell file's definitions); without a program, the robot file's tool in the world. No tkinter.

``tcp_from_model`` carries the model's TCP (the robot file's tool, what ``fk`` gives) to the
active tool's: active TCP = fk(q) @ tcp_from_model; the work object is world -> wobj.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ActiveFrames:
    tool: str | None = None  # a cell tool's name; None: the robot file's own tool
    wobj: str | None = None  # a cell work object's name; None: the world
    tcp_from_model: np.ndarray = field(default_factory=lambda: np.eye(4))
    world_from_wobj: np.ndarray = field(default_factory=lambda: np.eye(4))

    @property
    def default(self) -> bool:
        return self.tool is None and self.wobj is None

    @property
    def text(self) -> str:
        return (f"tool {self.tool or 'of the robot file'}, "
                f"{'work object ' + self.wobj if self.wobj else 'world'}")

    def tcp(self, model, q) -> np.ndarray:
        """The active tool's TCP in the world, (4, 4)."""
        return model.fk(q) @ self.tcp_from_model

    def tcp_in_wobj(self, model, q) -> np.ndarray:
        """The active tool's TCP in the active work object, (4, 4)."""
        return np.linalg.inv(self.world_from_wobj) @ self.tcp(model, q)

    def model_target(self, tcp_world) -> np.ndarray:
        """The model's TCP target that puts the active TCP at ``tcp_world`` (4, 4)."""
        return tcp_world @ np.linalg.inv(self.tcp_from_model)


WORLD = ActiveFrames()


def frames_of_move(move, world_from_wobj) -> ActiveFrames:
    """The frames a resolved program move uses (its ``flange_from_tcp`` carries the cell
    tool's TCP to the model's)."""
    return ActiveFrames(move.tool, None if move.wobj in (None, "world") else move.wobj,
                        np.linalg.inv(move.flange_from_tcp), np.asarray(world_from_wobj))
