"""``ros2-ik-server``: the robot's IK on the ROS 2 graph (see outputs/ros2/ik_server.py)."""

from __future__ import annotations

import sys

from cli.common import add_robot_argument, load_robot_arg, whole_number


def register(subparsers) -> None:
    server = subparsers.add_parser(
        "ros2-ik-server", help="answer IK requests on the ROS 2 graph (std_msgs/String JSON on "
                               "/NAME/ik_request and /NAME/ik_response; ROS_DOMAIN_ID)")
    add_robot_argument(server)
    server.add_argument("--name", default=None, metavar="NAME",
                        help="the topics' namespace (default er50_ik)")
    server.add_argument("--max-requests", type=whole_number, default=None, metavar="N",
                        help="solve N requests, then stop: once N are solved or "
                             "waiting, later ones are answered busy (the server is "
                             "stopping) (default: until Ctrl-C)")
    server.set_defaults(handler=run_ik_server)


def run_ik_server(args) -> int:
    from outputs.ros2.ik_server import DEFAULT_NAME, IkServer
    from outputs.ros2.output import valid_name

    name = valid_name(args.name or DEFAULT_NAME, "--name").strip("/")
    model = load_robot_arg(args)
    server = IkServer(model, name)
    server.start()
    try:
        print(f"IK server for {model.name} ready: requests on {server.request_topic}, answers "
              f"on {server.response_topic}", flush=True)
        answered = server.serve(args.max_requests)
    finally:
        server.close()
    print(f"answered {answered} requests ({server.busy} of them busy)", file=sys.stderr)
    return 0
