"""Link liveness on the autopilot's clock: packet loss, a slow SITL, duplicates and replays,
and an autopilot restart (``gcs.vehicle.state.TelemetryState``, pure)."""

from __future__ import annotations

import pytest

from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.urls import UrlError, check_video, http_like, mavlink_endpoint
from gcs.vehicle import EventKind
from gcs.vehicle.state import TelemetryState
from sim.autopilot.px4 import px4_custom_mode

_CODEC = Codec(1, 1)


def _wire(msg: object) -> object:
    (parsed,) = Codec(245, 191).feed_datagram(_CODEC.encode(msg))
    return parsed


def _heartbeat(main: int = 6) -> object:
    return _wire(mav.MAVLink_heartbeat_message(2, 12, 1 | 128, px4_custom_mode(main, 0), 4, 3))


def _position(boot_s: float) -> object:
    return _wire(mav.MAVLink_local_position_ned_message(int(boot_s * 1000), 1, 2, -3, 0, 0, 0))


def _attitude(boot_s: float) -> object:
    return _wire(mav.MAVLink_attitude_message(int(boot_s * 1000), 0, 0, 0, 0, 0, 0))


class Feed:
    """An autopilot streaming at 50 Hz whose clock runs ``rate`` times the wall's."""

    def __init__(self, state: TelemetryState, rate: float = 1.0) -> None:
        self.state, self.rate = state, rate
        self.wall = 0.0
        self.events: list[EventKind] = []
        self.take(_heartbeat())

    def take(self, msg: object) -> None:
        self.events += [e.kind for e in self.state.on_message(msg, self.wall)]

    def run(self, wall_s: float, *, deliver: bool = True, every: int = 1) -> None:
        """``wall_s`` of streaming (``deliver`` False: a blackout; ``every`` n: 1 in n arrives)."""
        steps = round(wall_s / 0.02)
        for i in range(steps):
            self.wall += 0.02
            boot = self.wall * self.rate
            if deliver and i % every == 0:
                self.take(_position(boot))
                self.take(_attitude(boot))
                if i % 50 == 0:
                    self.take(_heartbeat())
            self.events += [e.kind for e in self.state.check_link(self.wall)]


def test_heavy_packet_loss_is_not_an_outage() -> None:
    feed = Feed(TelemetryState(link_timeout_s=0.5))
    feed.run(10.0, every=3)  # two in three messages lost, a heartbeat now and then
    assert EventKind.LINK_LOST not in feed.events


def test_a_slow_sitl_counts_its_own_seconds() -> None:
    """Nominal speed 2, the SITL manages 0.5 of it: a 0.4 s wall gap is 0.4 s of its time."""
    state = TelemetryState(link_timeout_s=0.5, clock_speed=2.0)
    feed = Feed(state, rate=1.0)
    feed.run(5.0)
    assert state.rate == pytest.approx(1.0, rel=0.05)
    feed.run(0.4, deliver=False)
    assert EventKind.LINK_LOST not in feed.events  # 0.4 s of the SITL's time, under 0.5
    feed.run(0.2, deliver=False)
    assert EventKind.LINK_LOST in feed.events


def test_an_outage_is_lost_then_back_with_the_first_new_message() -> None:
    feed = Feed(TelemetryState(link_timeout_s=0.5))
    feed.run(3.0)
    feed.run(1.5, deliver=False)
    assert feed.events.count(EventKind.LINK_LOST) == 1 and EventKind.LINK_BACK not in feed.events
    feed.run(0.1)
    assert feed.events.count(EventKind.LINK_BACK) == 1 and feed.state.link_ok


def test_after_an_outage_the_next_heartbeat_says_its_mode_even_unchanged() -> None:
    """The link is back with the first telemetry; the supervisor decides on the mode, which
    the next HEARTBEAT reports again (the one before the outage may be stale)."""
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state)
    feed.run(3.0)
    feed.events.clear()
    feed.run(1.5, deliver=False)
    feed.take(_position(5.0))
    assert feed.events == [EventKind.LINK_LOST, EventKind.LINK_BACK]
    feed.take(_heartbeat())  # the same mode as before the outage
    assert feed.events[-1] is EventKind.MODE
    feed.take(_heartbeat())
    assert feed.events.count(EventKind.MODE) == 1  # only once


def test_unstamped_liveness_says_back_then_the_mode() -> None:
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state)
    for _ in range(3):
        feed.wall += 0.2
        feed.take(_heartbeat())
    feed.wall += 2.0
    feed.events += [e.kind for e in state.check_link(feed.wall)]
    feed.events.clear()
    feed.take(_heartbeat(main=4))  # AUTO: its mode changed in the outage
    assert feed.events == [EventKind.LINK_BACK, EventKind.MODE]


def test_replayed_and_duplicated_messages_do_not_count_as_news() -> None:
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state)
    feed.run(3.0)
    old = [_position(b) for b in (2.0, 2.5, 2.9)]
    for _ in range(40):  # a blackout with replays of old traffic arriving
        feed.wall += 0.05
        for msg in old:
            feed.take(msg)
        feed.events += [e.kind for e in state.check_link(feed.wall)]
    assert EventKind.LINK_LOST in feed.events and EventKind.LINK_BACK not in feed.events
    assert state.local_ned == (1.0, 2.0, -3.0) and state.boot_s == pytest.approx(3.0, abs=0.03)
    assert EventKind.REBOOTED not in feed.events  # the same three stamps over and over


def test_a_restart_is_a_run_of_new_stamps_far_behind() -> None:
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state)
    feed.run(20.0)
    feed.take(_position(0.5))  # one old packet: not a restart
    assert EventKind.REBOOTED not in feed.events
    for i in range(6):
        feed.take(_position(1.0 + 0.02 * i))
    assert feed.events.count(EventKind.REBOOTED) == 1 and state.reboots == 1
    assert state.boot_s == pytest.approx(1.1, abs=0.01)


@pytest.mark.parametrize(
    "url", ["bogus://x", "udpin:127.0.0.1", "udpin:127.0.0.1:99999", "tcp:[::1:5760", ""]
)
def test_bad_mavlink_urls(url: str) -> None:
    with pytest.raises(UrlError):
        mavlink_endpoint(url)


@pytest.mark.parametrize(
    "spec",
    ["http://[::1", "http://127.0.0.1:notaport/f.mjpg", "http://127.0.0.1:70000/f.mjpg",
     "http:///f.mjpg", "https://cam/f.mjpg"],
)  # fmt: skip
def test_bad_video_urls(spec: str) -> None:
    with pytest.raises(UrlError):
        check_video(spec)


def test_good_urls() -> None:
    for spec in ("http://127.0.0.1:8554/forward.mjpg", "0", "/tmp/video.mp4", "cv:rtsp://x/y"):
        check_video(spec)
    assert http_like("mqtt://u:p@h:1884", ("mqtt",), "").port == 1884
    assert mavlink_endpoint("tcp:[::1]:5760").host == "::1"


def test_a_restarted_autopilot_is_not_read_as_landed_before_the_restart_is_known() -> None:
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state)
    feed.run(20.0)
    disarmed = _wire(mav.MAVLink_heartbeat_message(2, 12, 1, px4_custom_mode(4, 3), 3, 3))
    feed.take(_position(0.2))  # the new boot's first message...
    feed.take(disarmed)  # ... and its HEARTBEAT, disarmed: not taken before the restart is known
    assert state.armed
    for i in range(1, 6):
        feed.take(_position(0.2 + 0.02 * i))
    assert EventKind.REBOOTED in feed.events
    feed.take(disarmed)
    assert not state.armed


def test_the_links_delay_is_half_the_median_round_trip_at_the_autopilots_pace() -> None:
    state = TelemetryState(link_timeout_s=0.5, clock_speed=2.0)
    assert state.link_delay_s == 0.0  # nothing measured
    for rtt in (0.4, 0.4, 2.0, 0.38, 0.42):  # one answer late on a busy loop
        state.round_trip(rtt)
    assert state.link_delay_s == pytest.approx(0.5 * 0.4 * 2.0)
    state.round_trip(float("nan"))  # not a round trip
    state.round_trip(-0.1)
    assert len(state.round_trips_s) == 5
    for _ in range(20):  # the link got faster: only the last ones count
        state.round_trip(0.02)
    assert state.link_delay_s == pytest.approx(0.02)


def test_an_outage_missed_at_the_old_pace_shows_on_the_autopilots_clock() -> None:
    """A SITL crawling at a tenth of its pace, then a blackout in which it runs 1.5 s of
    its time in 4.65 wall s: at the pace measured before, the silence reads 0.47 s, under
    the 0.5 s threshold. Its next message's clock shows the outage: lost and back at once,
    then the mode its next HEARTBEAT reports."""
    state = TelemetryState(link_timeout_s=0.5)
    feed = Feed(state, rate=0.1)
    feed.run(5.0)
    assert state.rate == pytest.approx(0.1, rel=0.05)
    feed.events.clear()
    boot = feed.wall * feed.rate
    for _ in range(465):  # the blackout, checked as the daemon does
        feed.wall += 0.01
        feed.events += [e.kind for e in state.check_link(feed.wall)]
    assert feed.events == []  # missed as it happened
    feed.take(_position(boot + 1.5))
    assert feed.events == [EventKind.LINK_LOST, EventKind.LINK_BACK]
    feed.take(_heartbeat())
    assert feed.events[-1] is EventKind.MODE
    feed.take(_position(boot + 1.52))
    assert feed.events.count(EventKind.LINK_LOST) == 1
