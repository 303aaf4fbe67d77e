"""``helipad console --mqtt URL``: the fleet page, every vehicle publishing on a broker.

    helipad console --mqtt mqtt://observer:PASSWORD@broker.local:1883 [--web [HOST:]PORT]

Serves, at ``http://127.0.0.1:8090/`` unless ``--web`` says otherwise, a page listing
every vehicle whose daemon publishes on the broker (``helipad run --mqtt …``): online or
offline (the bridge's retained status and last will), phase, authority, mode, failsafes,
recent alerts, when it was last heard from, and a link to the vehicle's own console when
its daemon serves one (``--web``). It only reads: log in as a user the broker's ACL lets
read ``helipad/#`` (the example ACL's ``observer``). No daemon is needed on this machine.
Runs until SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from gcs.commands import help_of
from gcs.errors import UsageError

__all__ = ["register"]

DEFAULT_LISTEN = "127.0.0.1:8090"


def register(sub: Any) -> None:
    p = sub.add_parser(
        "console",
        help=help_of("console"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--mqtt",
        metavar="URL",
        required=True,
        help="the broker: mqtt://user:password@host:port or mqtts://…",
    )
    p.add_argument(
        "--web",
        metavar="[HOST:]PORT",
        default=DEFAULT_LISTEN,
        help=f"where to serve the fleet page (default {DEFAULT_LISTEN})",
    )
    p.add_argument(
        "--topic-root",
        metavar="NAME",
        default="helipad",
        help="the first topic level the vehicles publish under (config mqtt.topic_prefix)",
    )
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    import asyncio

    from gcs.mqtt import MqttConfigError, parse_mqtt_url
    from gcs.urls import UrlError, listen_address

    try:
        broker = parse_mqtt_url(args.mqtt)
    except MqttConfigError as err:
        raise UsageError(f"--mqtt: {err}") from None
    try:
        listen = listen_address(args.web)
    except UrlError as err:
        raise UsageError(f"--web: {err}") from None
    if not args.topic_root or any(c in args.topic_root for c in "/+# "):
        raise UsageError(f"--topic-root {args.topic_root!r}: a name without / + # or spaces")
    return asyncio.run(_serve(broker, listen, args.topic_root))


async def _serve(broker: Any, listen: Any, topic_root: str) -> int:
    import asyncio

    from gcs.commands.run import install_stop_handlers
    from gcs.mqtt import FleetWatcher
    from gcs.web.fleet import FleetConsole

    stop = install_stop_handlers()
    watcher = FleetWatcher(broker, topic_root)
    try:
        page = FleetConsole(watcher, listen)
        async with page:
            print(f"helipad console: the fleet on {broker.redacted()} at {page.url}",
                  file=sys.stderr, flush=True)  # fmt: skip
            watching = asyncio.create_task(watcher.run(), name="fleet-watcher")
            await stop.wait()
            watching.cancel()
    except OSError as err:
        raise UsageError(f"--web {listen.host}:{listen.port}: cannot listen there: {err}") from None
    return 0
