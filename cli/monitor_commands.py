"""``monitor``: the live, read-only web page of a running controller (see monitor/)."""

from __future__ import annotations


def register(subparsers) -> None:
    from monitor.server import add_arguments

    monitor = subparsers.add_parser(
        "monitor", help="serve the live, read-only web page of the controller publishing to "
                        "--port (the window, replay or step with --monitor PORT)")
    add_arguments(monitor)
    monitor.set_defaults(handler=run_monitor)


def run_monitor(args) -> int:
    from monitor.server import serve

    return serve(args.port, args.bind, args.token, args.allow_host)
