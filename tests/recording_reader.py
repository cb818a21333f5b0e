"""Reading recordings back with readers we did not write: rosbags (AnyReader) and mcap-ros2-support.

Used by the recording tests: what they compare is what these libraries decode,
never our own encoders' view of the bytes.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np


def read_rosbags(path) -> dict[str, list]:
    """topic -> [(log time ns, decoded message)] in log-time order, decoded by rosbags
    from the message definitions embedded in the file."""
    from rosbags.highlevel import AnyReader

    topics = defaultdict(list)
    with AnyReader([Path(path)]) as reader:
        for connection, timestamp, raw in reader.messages():
            topics[connection.topic].append((timestamp, reader.deserialize(raw,
                                                                            connection.msgtype)))
    return dict(topics)


def rosbags_types(path) -> dict[str, str]:
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def read_mcap_ros2(path) -> dict[str, list]:
    """topic -> [(log time ns, decoded message)], decoded by mcap-ros2-support (file order)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics = defaultdict(list)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            topics[channel.topic].append((message.log_time, decoded))
    return dict(topics)


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def quaternion_matrix(x, y, z, w) -> np.ndarray:
    """The rotation of a unit quaternion, written out (not scipy's, which the writer uses)."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def compose_tf(message, root: str, tip: str, static=None) -> np.ndarray:
    """root -> tip as a 4x4 transform, walking the TFMessage's parent -> child transforms
    (and those of ``static``, the /tf_static TFMessage, for the fixed frames)."""
    links = [*message.transforms, *(static.transforms if static is not None else ())]
    by_child = {t.child_frame_id: t for t in links}
    transform = np.eye(4)
    frame = tip
    while frame != root:
        link = by_child[frame]
        step = np.eye(4)
        r = link.transform.rotation
        p = link.transform.translation
        step[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
        step[:3, 3] = (p.x, p.y, p.z)
        transform = step @ transform
        frame = link.header.frame_id
    return transform
