"""`racecar view`: the car live in Foxglove and in a browser, from one read-only
process (the monitor role suffices):

    racecar view                                   # ws://127.0.0.1:8765 and http://127.0.0.1:8080/
    racecar view --connect tcp/CAR:7447 --credentials monitor.json5 --view-host 0.0.0.0

Foxglove: Open connection → Foxglove WebSocket → ws://HOST:8765, then import
the layout racecar/view/layout.json. The web page needs nothing installed.
The views themselves take no credentials (like a Foxglove bridge): anyone who
reaches their ports sees the car, nobody can drive it. They listen on loopback
unless --view-host says otherwise."""
from __future__ import annotations

import argparse
import sys
import time

from racecar.operate.client import add_client_arguments, open_tool
from racecar.view.feed import ViewFeed
from runtime import access
from runtime.access import host_is_loopback
from runtime.params import ViewParams, load

ANNOUNCES = ("Foxglove: ", "web page: ")  # how each view's address line begins, once it listens
SPIN_PERIOD_S = 0.2  # how often the loop looks at the shutdown request


def register(sub: argparse._SubParsersAction) -> None:
    view = load(ViewParams)
    parser = sub.add_parser("view", help="watch the car live: a Foxglove WebSocket server and a web page (read-only)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_view_arguments(parser, view)
    add_client_arguments(parser, access.MONITOR)
    parser.set_defaults(func=cmd_view)


def add_view_arguments(parser: argparse.ArgumentParser, view: ViewParams) -> None:
    """The view's flags, the same names in `racecar view` and `racecar up --view`. A port of 0 is any
    free one, as for the router's --port (the address line says which); --no-* leaves a view out."""
    parser.add_argument("--view-host", default=view.host, help="address the views listen on (default %(default)s)")
    parser.add_argument("--foxglove-port", type=int, default=view.foxglove_port,
                        help="Foxglove WebSocket port (default %(default)s; 0: any free port)")
    parser.add_argument("--web-port", type=int, default=view.web_port,
                        help="web page port (default %(default)s; 0: any free port)")
    parser.add_argument("--no-foxglove", action="store_true", help="no Foxglove server")
    parser.add_argument("--no-web", action="store_true", help="no web page")


def view_flags(args: argparse.Namespace) -> list[str]:
    """The flags of `racecar view` that give it what `args` asked (racecar up --view)."""
    return [f"--view-host={args.view_host}", f"--foxglove-port={args.foxglove_port}", f"--web-port={args.web_port}",
            *(["--no-foxglove"] if args.no_foxglove else []), *(["--no-web"] if args.no_web else [])]


def views_asked(args: argparse.Namespace) -> int:
    return (not args.no_foxglove) + (not args.no_web)


def cmd_view(args: argparse.Namespace) -> int:
    opened = open_tool(args, "view")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    with node:
        feed = ViewFeed(node)
        try:
            if not args.no_foxglove:
                from racecar.view.foxglove_live import FoxgloveLive  # foxglove-sdk only when Foxglove is served

                foxglove = FoxgloveLive(args.view_host, args.foxglove_port)
                feed.add(foxglove)
                print(f"{ANNOUNCES[0]}{foxglove.url} (Foxglove: Open connection → Foxglove WebSocket)", flush=True)
            if not args.no_web:
                from racecar.view.web import WebView

                web = WebView(args.view_host, args.web_port, feed.dashboard)
                feed.add(web)
                print(f"{ANNOUNCES[1]}{web.url}", flush=True)
        except OSError as exc:
            feed.close()
            print(f"racecar view: cannot listen on {args.view_host}: {exc}", file=sys.stderr)
            return 1
        if not host_is_loopback(args.view_host):
            print(f"racecar view: listening on {args.view_host} without credentials: whoever reaches it sees the car "
                  "(read-only)", file=sys.stderr)
        try:
            while not shutdown.requested:
                node.spin_until(time.monotonic() + SPIN_PERIOD_S)
        finally:
            feed.close()
    return 0
