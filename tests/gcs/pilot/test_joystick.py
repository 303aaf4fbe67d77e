"""The real pygame joystick path, driven by an SDL virtual joystick in pygame's own SDL."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from gcs.pilot import PilotMerger, check_pilot_source
from gcs.pilot.joystick import AxisMap, JoystickConfig, JoystickError, JoystickSource
from gcs.pilot.virtual_joystick import VirtualJoystick


@pytest.fixture
def virtual() -> Iterator[VirtualJoystick]:
    with VirtualJoystick() as vj:
        yield vj


def test_a_deflection_comes_out_as_pilot_input_within_one_poll(virtual: VirtualJoystick) -> None:
    config = JoystickConfig(device_index=virtual.device_index, dead_zone=0.0, expo=0.0)
    source = JoystickSource(config)
    assert source.device_name.startswith("Virtual")
    centred = source.latest(1.0)
    assert centred is not None and (centred.forward, centred.up) == (0.0, 0.0)
    virtual.set_sticks(forward=0.5, right=-0.25, up=1.0, yaw=-1.0, config=config)
    got = source.latest(1.02)  # the very next poll
    assert got is not None
    assert got.forward == pytest.approx(0.5, abs=1e-3)
    assert got.right == pytest.approx(-0.25, abs=1e-3)
    assert got.up == pytest.approx(1.0, abs=1e-3)
    assert got.yaw == pytest.approx(-1.0, abs=1e-3)
    assert (got.stamp_s, got.source, got.resume_autonomy) == (1.02, "joystick", False)
    # SDL's raw sign: the forward axis (right stick Y) is inverted by the default mapping
    virtual.set_axis(config.forward.axis, -0.5)
    assert source.latest(1.04).forward == pytest.approx(0.5, abs=1e-3)  # type: ignore[union-attr]


def test_the_joystick_source_conforms(virtual: VirtualJoystick) -> None:
    config = JoystickConfig(device_index=virtual.device_index)
    source = JoystickSource(config)
    t = [0.0]

    def drive(
        forward: float, right: float, up: float, yaw: float, resume: bool, now: float
    ) -> None:
        virtual.set_sticks(forward, right, up, yaw, config=config, resume=resume)
        t[0] = now + 0.02

    check_pilot_source(source, drive, lambda: t[0])


def test_dead_zone_expo_and_the_resume_button_on_the_real_path(virtual: VirtualJoystick) -> None:
    config = JoystickConfig(
        device_index=virtual.device_index,
        forward=AxisMap(1, invert=True),
        up=AxisMap(4, invert=True),
        dead_zone=0.1,
        expo=0.5,
        resume_button=3,
    )
    source = JoystickSource(config)
    virtual.set_sticks(forward=0.09, yaw=0.5, config=config)  # forward inside the dead zone
    got = source.latest(0.0)
    assert got is not None and got.forward == 0.0
    y = (0.5 - 0.1) / 0.9
    assert got.yaw == pytest.approx(0.5 * y + 0.5 * y**3, abs=2e-3)
    virtual.set_button(3, True)
    assert source.latest(0.02).resume_autonomy  # type: ignore[union-attr]
    virtual.set_button(3, False)
    assert not source.latest(0.04).resume_autonomy  # type: ignore[union-attr]


def test_joystick_takes_over_in_the_merger_when_deflected(virtual: VirtualJoystick) -> None:
    from control.signals import PilotInput
    from gcs.pilot import MqttPilotSource

    config = JoystickConfig(device_index=virtual.device_index)
    joy, mqtt = JoystickSource(config), MqttPilotSource()
    merger = PilotMerger([joy, mqtt])
    mqtt.push(PilotInput(0.4, 0.0, 0.0, 0.0, 10.0, "mqtt"))
    assert merger.sample(10.0).source == "mqtt"  # type: ignore[union-attr]
    virtual.set_sticks(right=0.7, config=config)
    got = merger.sample(10.02)
    assert got is not None and got.source == "joystick" and got.right > 0.5


def test_missing_devices_and_impossible_mappings_are_clear_errors(virtual: VirtualJoystick) -> None:
    with pytest.raises(JoystickError, match="not found"):
        JoystickSource(JoystickConfig(device_index=virtual.device_index + 5))
    with pytest.raises(JoystickError, match="has 6 axes"):
        JoystickSource(JoystickConfig(device_index=virtual.device_index, yaw=AxisMap(9)))
    with pytest.raises(ValueError, match="four different axes"):
        JoystickConfig(forward=AxisMap(1), up=AxisMap(1))
    with pytest.raises(ValueError, match="dead_zone"):
        JoystickConfig(dead_zone=0.7)
    assert JoystickConfig.from_axes((4, 3, 1, 0), (True, False, True, False)) == JoystickConfig()
    with pytest.raises(ValueError, match="4 entries"):
        JoystickConfig.from_axes((4, 3, 1), (True, False, True))


def test_an_unplugged_joystick_gives_no_input_instead_of_raising() -> None:
    vj = VirtualJoystick()
    source = JoystickSource(JoystickConfig(device_index=vj.device_index))
    assert source.latest(0.0) is not None
    vj.close()
    assert source.latest(0.02) is None
