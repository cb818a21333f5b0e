"""The ROS 1 node: a child process of :class:`~outputs.ros1.output.RosOutput`.

``python -m outputs.ros1.node --topic T --joints a,b,...`` reads sample frames
(:mod:`outputs.ros1.protocol`) on stdin and publishes them as
``sensor_msgs/JointState``; it answers queries on stdout and ends at end of
input. Only this process imports rospy (one node per process, registered once).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

from outputs.ros1.protocol import COUNT, DROPPED, HALT, SAMPLE, frame_layout

# Publish synchronously (no queue thread): measured here, a queue adds about 1 ms
# to the subscriber's p99 interval jitter. A node that cannot keep up is noticed
# by the controller instead (its pipe fills: the stream fails, it does not block).
PUBLISHER_QUEUE = None


def main(argv) -> int:
    """The child process: read frames on stdin, publish JointState, answer on stdout."""
    parser = argparse.ArgumentParser(prog="outputs.ros1.node")
    parser.add_argument("--topic", required=True)
    parser.add_argument("--joints", required=True)
    args = parser.parse_args(argv)
    names = args.joints.split(",")
    try:
        import rospy
        from sensor_msgs.msg import JointState

        rospy.init_node("er50_controller", anonymous=True, disable_signals=True)
        publisher = rospy.Publisher(args.topic, JointState, queue_size=PUBLISHER_QUEUE)
    except Exception as exc:  # report any start-up failure to the parent as one line
        print(f"error {exc.__class__.__name__}: {exc}", flush=True)
        return 1
    print("ready", flush=True)
    n = len(names)
    layout = frame_layout(n)
    size = 1 + layout.size
    message = JointState()
    message.name = names
    fd = sys.stdin.fileno()
    buffer = b""
    dropped = 0
    try:
        while True:
            chunk = os.read(fd, 65536)  # everything queued, so a halt is seen at once
            if not chunk:
                break  # the controller closed the output
            buffer += chunk
            count = len(buffer) // size
            frames = [buffer[i * size:(i + 1) * size] for i in range(count)]
            buffer = buffer[count * size:]
            halts = [i for i, f in enumerate(frames) if f[:1] == HALT]
            if halts:  # the samples queued before the last halt are never published
                frames = [f for f in frames[:halts[-1]] if f[:1] != SAMPLE] + \
                    frames[halts[-1] + 1:]
            for frame in frames:
                kind = frame[:1]
                if kind == SAMPLE:
                    values = layout.unpack(frame[1:])
                    if time.monotonic() > values[1]:
                        dropped += 1  # late: published now it would be a jump downstream
                        continue
                    message.header.stamp = rospy.Time.now()
                    message.position = values[2:2 + n]
                    velocity = values[2 + n:]
                    message.velocity = () if math.isnan(velocity[0]) else velocity
                    publisher.publish(message)
                elif kind == COUNT:
                    print(f"count {publisher.get_num_connections()}", flush=True)
                elif kind == DROPPED:
                    print(f"dropped {dropped}", flush=True)
    finally:
        rospy.signal_shutdown("controller closed the output")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
