"""The merger: the most recently active source wins; stale sources drop out."""

from __future__ import annotations

import pytest

from control.signals import PilotInput
from gcs.pilot import MqttPilotSource, PilotMerger, PushedPilotSource, check_pilot_source


def _stick(forward: float, t: float, source: str, resume: bool = False) -> PilotInput:
    return PilotInput(forward, 0.0, 0.0, 0.0, stamp_s=t, source=source, resume_autonomy=resume)


def test_whoever_moved_a_stick_last_has_the_input() -> None:
    joy, mqtt = PushedPilotSource("joystick", stale_after_s=0.5), MqttPilotSource()
    merger = PilotMerger([joy, mqtt])
    assert merger.sample(0.0) is None and merger.owner is None
    joy.push(_stick(0.0, 1.0, "joystick"))  # a centred joystick on the desk
    assert merger.sample(1.0).source == "joystick"  # type: ignore[union-attr]
    mqtt.push(_stick(0.6, 1.1, "mqtt"))
    joy.push(_stick(0.0, 1.2, "joystick"))  # newer, but centred: does not take over
    got = merger.sample(1.2)
    assert got is not None and (got.source, got.forward) == ("mqtt", 0.6)
    joy.push(_stick(-0.4, 1.3, "joystick"))  # the local pilot grabs the stick
    got = merger.sample(1.3)
    assert got is not None and (got.source, got.forward) == ("joystick", -0.4)
    assert merger.owner == "joystick"
    joy.push(_stick(0.0, 1.35, "joystick"))  # lets go: still the owner, centred
    got = merger.sample(1.35)
    assert got is not None and (got.source, got.forward) == ("joystick", 0.0)
    assert merger.sample(2.0) is None  # both silent for > 0.5 s: no pilot input


def test_a_stale_owner_hands_over_and_resume_counts_as_activity() -> None:
    a, b = PushedPilotSource("a"), PushedPilotSource("b")
    merger = PilotMerger([a, b])
    a.push(_stick(0.9, 0.0, "a"))
    b.push(_stick(0.0, 0.1, "b", resume=True))
    assert merger.sample(0.1).source == "b"  # type: ignore[union-attr]
    a.push(_stick(0.9, 0.2, "a"))
    assert merger.sample(0.2).source == "a"  # type: ignore[union-attr]
    b.push(_stick(0.0, 0.3, "b"))  # b keeps sending, centred
    assert merger.sample(0.65).source == "a"  # type: ignore[union-attr]
    assert merger.sample(0.75).source == "b"  # type: ignore[union-attr] # a went silent


def test_sources_relabel_samples_and_bad_setups_are_refused() -> None:
    src = MqttPilotSource()
    src.push(_stick(0.1, 0.0, "elsewhere"))
    assert src.latest(0.0).source == "mqtt"  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="distinct"):
        PilotMerger([MqttPilotSource(), MqttPilotSource()])
    with pytest.raises(ValueError, match="stale_after_s"):
        PushedPilotSource("x", stale_after_s=0.0)


def test_the_mqtt_source_conforms() -> None:
    src, t = MqttPilotSource(), [5.0]

    def drive(
        forward: float, right: float, up: float, yaw: float, resume: bool, now: float
    ) -> None:
        src.push(PilotInput(forward, right, up, yaw, now, "mqtt", resume))

    check_pilot_source(src, drive, lambda: t[0])
