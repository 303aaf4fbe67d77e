"""A local joystick or gamepad through pygame/SDL, headless, as a :class:`PilotSource`.

``JoystickSource(config).latest(now_s)`` pumps SDL (which refreshes the device state),
reads the mapped axes, applies dead zone and expo, and returns a :class:`PilotInput` --
the current stick position at the time of the call. Joystick events are blocked so the
queue never fills; nothing here opens a window (``SDL_VIDEODRIVER=dummy``) and the device
is read even without focus (``SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS=1``).

Call it from one thread (the daemon's loop); a poll costs tens of microseconds.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from control.signals import PilotInput

from .shaping import shape_axis

__all__ = ["AxisMap", "JoystickConfig", "JoystickError", "JoystickSource", "init_pygame_headless"]


class JoystickError(RuntimeError):
    """No such joystick, or a mapping that does not fit the device."""


@dataclass(frozen=True)
class AxisMap:
    """One SDL axis index, optionally inverted (SDL's Y axes are positive *down*)."""

    axis: int
    invert: bool = False

    def __post_init__(self) -> None:
        if not 0 <= self.axis < 64:
            raise ValueError(f"axis index {self.axis} must be in 0..63")


@dataclass(frozen=True)
class JoystickConfig:
    """Defaults fit an Xbox-style pad in mode 2 (left stick: throttle and yaw; right
    stick: pitch and roll) as SDL reports it: axes 0/1 left X/Y, 3/4 right X/Y."""

    device_index: int = 0
    forward: AxisMap = field(default_factory=lambda: AxisMap(4, invert=True))
    right: AxisMap = field(default_factory=lambda: AxisMap(3))
    up: AxisMap = field(default_factory=lambda: AxisMap(1, invert=True))
    yaw: AxisMap = field(default_factory=lambda: AxisMap(0))
    dead_zone: float = 0.08
    expo: float = 0.3
    resume_button: int | None = 0  # "A": back to autonomy; None = no button

    def __post_init__(self) -> None:
        if self.device_index < 0:
            raise ValueError(f"device_index={self.device_index} must be >= 0")
        if not 0.0 <= self.dead_zone < 0.5:
            raise ValueError(f"dead_zone={self.dead_zone} must be in [0, 0.5)")
        if not 0.0 <= self.expo <= 1.0:
            raise ValueError(f"expo={self.expo} must be in [0, 1]")
        axes = [self.forward.axis, self.right.axis, self.up.axis, self.yaw.axis]
        if len(set(axes)) != 4:
            raise ValueError(f"forward/right/up/yaw need four different axes, got {axes}")
        if self.resume_button is not None and not 0 <= self.resume_button < 64:
            raise ValueError(f"resume_button={self.resume_button} must be in 0..63 or None")

    @classmethod
    def from_axes(
        cls,
        axes: Sequence[int],
        invert: Sequence[bool],
        *,
        device_index: int = 0,
        dead_zone: float = 0.08,
        expo: float = 0.3,
        resume_button: int | None = 0,
    ) -> JoystickConfig:
        """From ``gcs.config``'s ``pilot`` section: axes and inversions in the order
        (forward, right, up, yaw), e.g. ``axes=(4, 3, 1, 0), invert=(True, False, True, False)``."""
        if len(axes) != 4 or len(invert) != 4:
            raise ValueError("axes and invert need 4 entries each: forward, right, up, yaw")
        maps = [AxisMap(a, bool(i)) for a, i in zip(axes, invert, strict=True)]
        return cls(
            device_index=device_index,
            forward=maps[0],
            right=maps[1],
            up=maps[2],
            yaw=maps[3],
            dead_zone=dead_zone,
            expo=expo,
            resume_button=resume_button,
        )


def init_pygame_headless() -> Any:
    """Import and initialise pygame's display (dummy) and joystick subsystems; the module."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    if not pygame.display.get_init():
        pygame.display.init()  # event pumping needs the (dummy) video subsystem
    if not pygame.joystick.get_init():
        pygame.joystick.init()
    pygame.event.set_blocked(
        [
            pygame.JOYAXISMOTION,
            pygame.JOYBALLMOTION,
            pygame.JOYHATMOTION,
            pygame.JOYBUTTONDOWN,
            pygame.JOYBUTTONUP,
            pygame.CONTROLLERAXISMOTION,
            pygame.CONTROLLERBUTTONDOWN,
            pygame.CONTROLLERBUTTONUP,
        ]
    )
    return pygame


class JoystickSource:
    """The local joystick as a pilot source (``name`` = ``"joystick"``)."""

    name = "joystick"

    def __init__(self, config: JoystickConfig | None = None) -> None:
        self.config = config or JoystickConfig()
        self._pg = init_pygame_headless()
        count = self._pg.joystick.get_count()
        if self.config.device_index >= count:
            raise JoystickError(
                f"joystick {self.config.device_index} not found ({count} connected); "
                "plug one in or pick another device_index"
            )
        self._stick = self._pg.joystick.Joystick(self.config.device_index)
        self._instance_id = int(self._stick.get_instance_id())
        self._unplugged = False  # it does not come back: make a new source after a replug
        self._check_fits()

    def _check_fits(self) -> None:
        c, n_axes = self.config, self._stick.get_numaxes()
        for name in ("forward", "right", "up", "yaw"):
            axis = getattr(c, name).axis
            if axis >= n_axes:
                raise JoystickError(
                    f"{name} is mapped to axis {axis} but {self.device_name!r} has {n_axes} axes"
                )
        if c.resume_button is not None and c.resume_button >= self._stick.get_numbuttons():
            raise JoystickError(f"resume_button {c.resume_button} does not exist on this device")

    @property
    def device_name(self) -> str:
        return str(self._stick.get_name())

    @property
    def instance_id(self) -> int:
        return self._instance_id

    def _read(self, mapping: AxisMap) -> float:
        raw = float(self._stick.get_axis(mapping.axis))
        value = -raw if mapping.invert else raw
        return shape_axis(value, self.config.dead_zone, self.config.expo)

    def latest(self, now_s: float) -> PilotInput | None:
        """Pump SDL and read the sticks now; ``None`` once the device was unplugged."""
        c = self.config
        try:
            self._pg.event.pump()
            for event in self._pg.event.get(self._pg.JOYDEVICEREMOVED, pump=False):
                if event.instance_id == self._instance_id:
                    self._unplugged = True
            if self._unplugged or not self._stick.get_init():
                return None
            pressed = c.resume_button is not None and bool(self._stick.get_button(c.resume_button))
            forward, right = self._read(c.forward), self._read(c.right)
            up, yaw = self._read(c.up), self._read(c.yaw)
        except self._pg.error:  # unplugged, or SDL shut down under us
            return None
        return PilotInput(forward, right, up, yaw, now_s, self.name, resume_autonomy=pressed)
