"""Flight logs: everything written comes back; the tlog is read by pymavlink and
mavlogdump.py; a writer killed with SIGKILL loses at most the last second; torn last
lines are tolerated, corruption elsewhere is an error."""

from __future__ import annotations

import asyncio
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil
from pymavlink.dialects.v20 import common

from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    Setpoint,
    Telemetry,
    VehicleRequest,
)
from gcs.flightlog import (
    DECISION_SCHEMA,
    FlightLog,
    FlightLogError,
    decision_record,
    flight_dir_name,
    read_flight,
)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]


def _decision(i: int) -> Decision:
    return Decision(
        setpoint=Setpoint(0.1 * i, -0.2, 0.05, 0.0),
        phase=Phase.ALIGN,
        mode=Mode.AUTONOMOUS,
        authority=Authority.AUTONOMY,
        camera=CameraName.DOWN,
        request=VehicleRequest.LAND if i == 2 else None,
        cell=13 if i % 2 else None,
        deviation=0 if i % 2 else 3,
        rewards=(1.0, 0.0, -0.5),
        reasons=("field",),
        events=("phase align",) if i == 0 else (),
    )


def _telemetry(i: int) -> Telemetry:
    return Telemetry(
        stamp_s=float(i),
        altitude_m=1.2,
        north_m=-0.5 + 0.1 * i,
        east_m=float("nan"),
        yaw_rad=0.0,
        v_forward_m_s=0.1,
        v_right_m_s=0.0,
        v_down_m_s=0.0,
        armed=True,
        in_air=True,
    )


def test_decision_record_follows_the_schema() -> None:
    obs = Observation(CameraName.DOWN, 0.01, -0.02, 0.3, 0.9, 4.5, distance_m=None)
    record = decision_record(_decision(2), obs, _telemetry(2), 4.5, frame_seq=7)
    assert record["schema"] == DECISION_SCHEMA
    assert list(record)[:15] == [
        "schema",
        "t_s",
        "phase",
        "mode",
        "authority",
        "camera",
        "request",
        "setpoint",
        "cell",
        "deviation",
        "rewards",
        "reasons",
        "events",
        "observation",
        "telemetry",
    ]
    assert record["phase"] == "align" and record["request"] == "land" and record["cell"] is None
    assert record["setpoint"] == {
        "forward_m_s": 0.2,
        "right_m_s": -0.2,
        "down_m_s": 0.05,
        "yaw_rate_rad_s": 0.0,
    }
    assert record["observation"]["camera"] == "down" and record["observation"]["distance_m"] is None
    assert record["telemetry"]["east_m"] is None  # NaN is written as null
    assert record["rewards"] == [1.0, 0.0, -0.5] and record["frame_seq"] == 7
    json.dumps(record, allow_nan=False)


def test_everything_written_reads_back(tmp_path: Path) -> None:
    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    packets = [
        common.MAVLink_heartbeat_message(2, 12, 129, 6 << 16, 4, 3).pack(mav),
        common.MAVLink_attitude_message(1000, 0.1, -0.2, 1.5, 0.0, 0.0, 0.0).pack(mav),
        common.MAVLink_set_position_target_local_ned_message(
            1200, 1, 1, 8, 0x5C7, 0, 0, 0, 0.5, 0, 0.1, 0, 0, 0, 0, 0.2
        ).pack(mav),
    ]
    start = 1_700_000_000.25
    with FlightLog(
        tmp_path, config_toml="[link]\nsysid = 1\n", start_unix_s=start, flight_id="abc123"
    ) as log:
        assert log.path == tmp_path / "20231114T221320Z-abc123"
        assert flight_dir_name(start, "abc123") == log.path.name
        for i, packet in enumerate(packets):
            log.write_mavlink(packet, start + i * 0.5)
        for i in range(5):
            log.write_decision(decision_record(_decision(i), None, _telemetry(i), i * 0.1))
        log.write_event("phase", 0.0, "search -> align", **{"from": "search", "to": "align"})
        log.write_event("failsafe", 0.3, "no frame for 0.5 s", name="no_frame_zero")
        log.write_event("pad", 0.0, north_m=0.0, east_m=0.0)
        log.update_summary(landed=True, touchdown_error_m=0.12, pad={"north_m": 0.0, "east_m": 0.0})
    assert log.closed_ok
    flight = read_flight(log.path)
    assert [d["setpoint"]["forward_m_s"] for d in flight.decisions] == pytest.approx(
        [0, 0.1, 0.2, 0.3, 0.4]
    )
    assert [e["kind"] for e in flight.events] == ["phase", "failsafe", "pad"]
    assert flight.events[1]["name"] == "no_frame_zero" and flight.events[0]["to"] == "align"
    assert flight.config_text == "[link]\nsysid = 1\n"
    assert flight.summary is not None and flight.summary["complete"] is True
    assert flight.summary["decisions"] == 5 and flight.summary["mavlink_packets"] == 3
    assert flight.summary["touchdown_error_m"] == 0.12 and flight.torn_lines == 0
    assert flight.tlog_path == log.path / "mavlink.tlog"

    # the tlog is a standard one: pymavlink reads every packet with our timestamps
    conn = mavutil.mavlink_connection(str(flight.tlog_path))
    read = []
    while (msg := conn.recv_match()) is not None:
        read.append((msg.get_type(), msg._timestamp))
    assert [t for t, _ in read] == ["HEARTBEAT", "ATTITUDE", "SET_POSITION_TARGET_LOCAL_NED"]
    assert [ts for _, ts in read] == pytest.approx([start, start + 0.5, start + 1.0], abs=1e-6)
    dump = subprocess.run(
        [str(Path(sys.executable).parent / "mavlogdump.py"), str(flight.tlog_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert dump.returncode == 0, dump.stderr
    assert "HEARTBEAT" in dump.stdout and "SET_POSITION_TARGET_LOCAL_NED" in dump.stdout


def test_async_with_and_writes_from_other_threads(tmp_path: Path) -> None:
    async def main() -> Path:
        async with FlightLog(tmp_path, flush_interval_s=0.05) as log:

            def writer(k: int) -> None:
                for j in range(200):
                    log.write_event("info", k, str(j))

            threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            await asyncio.sleep(0.2)  # the flusher has written them before close
            assert len((log.path / "events.jsonl").read_bytes().splitlines()) == 800
        return log.path

    flight = read_flight(asyncio.run(main()))
    assert len(flight.events) == 800
    for k in range(4):
        mine = [int(e["message"]) for e in flight.events if e["t_s"] == k]
        assert mine == list(range(200))  # each writer's order is kept


def test_an_exception_in_the_flight_is_recorded(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError), FlightLog(tmp_path) as log:
        log.write_event("info", 0.0, "before")
        raise RuntimeError("link died")
    flight = read_flight(log.path)
    assert flight.summary is not None and flight.summary["error"] == "RuntimeError: link died"
    assert flight.summary["complete"] is True and len(flight.events) == 1


def test_a_killed_writer_loses_at_most_the_last_second(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "writer_process.py"), str(tmp_path), "0.5"],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.stdout is not None
    path = Path(proc.stdout.readline().strip())
    time.sleep(3.0)
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    flight = read_flight(path)
    index = [d["i"] for d in flight.decisions]
    assert index == list(range(len(index))), "records lost or reordered before the end"
    last = flight.decisions[-1]["t_s"]
    print(f"{len(index)} decisions; the last written {killed_at - last:.3f} s before the kill")
    assert killed_at - last < 1.0
    assert flight.summary is not None and flight.summary["complete"] is False
    assert flight.notes and "not closed" in flight.notes[0]
    assert flight.events and killed_at - flight.events[-1]["t_s"] < 1.2
    conn = mavutil.mavlink_connection(str(flight.tlog_path))
    beats = []
    while (msg := conn.recv_match(type="HEARTBEAT")) is not None:
        beats.append(msg.custom_mode)
    assert beats == list(range(0, 10 * len(beats), 10)) and killed_at - conn._timestamp < 1.2


def _flight_with_lines(tmp_path: Path, lines: list[bytes]) -> Path:
    folder = tmp_path / "f"
    folder.mkdir()
    (folder / "decisions.jsonl").write_bytes(b"".join(lines))
    return folder


def test_a_torn_last_line_is_skipped(tmp_path: Path) -> None:
    good = json.dumps({"schema": DECISION_SCHEMA, "t_s": 1.0}).encode() + b"\n"
    folder = _flight_with_lines(tmp_path, [good, good, b'{"schema": "helipad.deci', b"\x00" * 64])
    flight = read_flight(folder)
    assert len(flight.decisions) == 2 and flight.torn_lines == 1


def test_corruption_elsewhere_and_non_flights_are_errors(tmp_path: Path) -> None:
    good = json.dumps({"schema": DECISION_SCHEMA, "t_s": 1.0}).encode() + b"\n"
    folder = _flight_with_lines(tmp_path, [good, b"{not json\n", good])
    with pytest.raises(FlightLogError, match=r"decisions.jsonl:2: corrupt record"):
        read_flight(folder)
    (folder / "decisions.jsonl").write_bytes(
        json.dumps({"schema": "helipad.decision/9"}).encode() + b"\n"
    )
    with pytest.raises(FlightLogError, match="newer helipad"):
        read_flight(folder)
    with pytest.raises(FlightLogError, match="is not a folder"):
        read_flight(tmp_path / "missing")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FlightLogError, match="is not a flight log"):
        read_flight(empty)


def test_flush_interval_is_bounded(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"flush_interval_s must be in \(0, 1\]"):
        FlightLog(tmp_path, flush_interval_s=2.0)
    assert not any(tmp_path.iterdir())
    assert math.isfinite(FlightLog(tmp_path).start_unix_s)
