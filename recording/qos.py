"""Each topic's ``offered_qos_profiles`` channel metadata, as rosbag2 writes it into MCAP.

``ros2 bag play`` offers each topic the QoS recorded in its channel's
``offered_qos_profiles`` (a YAML list of profiles); without it every topic is
replayed volatile, so a late subscriber such as RViz 2 never gets
``/robot_description`` nor ``/tf_static``. The profiles are those these topics'
usual publishers offer: robot_state_publisher (``/robot_description``: reliable,
transient local, depth 1), tf2_ros' static broadcaster (``/tf_static``, the same)
and dynamic one (``/tf``: depth 100), rcl's ``/rosout`` (transient local, depth
1000, lifespan 10 s), rclcpp's default depth 10 for the rest; all reliable.

The YAML is rosbag2_storage's (src/qos.cpp) as yaml-cpp dumps it, with the
policies as rmw's integers (rmw/types.h). That is the form Humble's reader
requires (it reads each policy ``as<int>``); Jazzy's and Kilted's readers
detect it (rosbag2 metadata version 8) as well as their own policy names, so one
file replays on all three. Durations are ``{sec, nsec}``; unset ones are
RMW_DURATION_INFINITE, as rmw reports a publisher's defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

# rmw/types.h
HISTORY_KEEP_LAST = 1
RELIABILITY_RELIABLE = 1
DURABILITY_TRANSIENT_LOCAL, DURABILITY_VOLATILE = 1, 2
LIVELINESS_AUTOMATIC = 1
INFINITE = (9_223_372_036, 854_775_807)  # RMW_DURATION_INFINITE as (sec, nsec)
METADATA_KEY = "offered_qos_profiles"


@dataclass(frozen=True)
class Profile:
    depth: int
    durability: int = DURABILITY_VOLATILE
    lifespan: tuple[int, int] = INFINITE  # (sec, nsec)


LATCHED = Profile(1, DURABILITY_TRANSIENT_LOCAL)
DEFAULT = Profile(10)
PROFILES = {
    "/robot_description": LATCHED,
    "/tf_static": LATCHED,
    "/tf": Profile(100),
    "/rosout": Profile(1000, DURABILITY_TRANSIENT_LOCAL, (10, 0)),
}


def offered_qos_profiles(topic: str) -> str:
    """The YAML rosbag2 keeps for ``topic`` (one profile), without a final newline."""
    profile = PROFILES.get(topic, DEFAULT)

    def duration(name, value):
        return [f"  {name}:", f"    sec: {value[0]}", f"    nsec: {value[1]}"]

    lines = [f"- history: {HISTORY_KEEP_LAST}", f"  depth: {profile.depth}",
             f"  reliability: {RELIABILITY_RELIABLE}", f"  durability: {profile.durability}",
             *duration("deadline", INFINITE), *duration("lifespan", profile.lifespan),
             f"  liveliness: {LIVELINESS_AUTOMATIC}",
             *duration("liveliness_lease_duration", INFINITE),
             "  avoid_ros_namespace_conventions: false"]
    return "\n".join(lines)


def channel_metadata(topic: str) -> dict[str, str]:
    return {METADATA_KEY: offered_qos_profiles(topic)}
