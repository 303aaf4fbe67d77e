"""A flight-log writer to be killed with SIGKILL: decisions at 200 Hz, a MAVLink packet
and an event with every tenth, each stamped with the wall clock (``t_s`` = time.time())."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common

from gcs.flightlog import FlightLog

root = Path(sys.argv[1])
log = FlightLog(root, config_toml="[link]\n", flush_interval_s=float(sys.argv[2])).open()
print(log.path, flush=True)
mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
i = 0
while True:
    now = time.time()
    log.write_decision({"schema": "helipad.decision/1", "t_s": now, "i": i})
    if i % 10 == 0:
        msg = common.MAVLink_heartbeat_message(2, 12, 0, i, 4, 3)
        log.write_mavlink(msg.pack(mav), now)
        log.write_event("info", now, "tick", i=i)
    i += 1
    time.sleep(0.005)
