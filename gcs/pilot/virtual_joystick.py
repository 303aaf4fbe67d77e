"""A virtual joystick inside pygame's own SDL, for tests and ``helipad teleop`` demos.

SDL 2.0.14+ can attach a software joystick (``SDL_JoystickAttachVirtual``) that the rest
of SDL -- and so pygame -- sees as a real device: the values set here come out of
``pygame.joystick.Joystick.get_axis`` after the next event pump, exactly the path a USB
gamepad takes. The functions are reached with ctypes in the SDL library pygame loaded
(its bundled ``pygame.libs/libSDL2-2*.so``; the same handle, hence the same joystick
list), after :func:`gcs.pilot.joystick.init_pygame_headless`.

    with VirtualJoystick() as vj:
        source = JoystickSource(JoystickConfig(device_index=vj.device_index))
        vj.set_sticks(forward=0.5)
        source.latest(now_s).forward  # > 0
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
from types import TracebackType
from typing import Self

from .joystick import JoystickConfig, init_pygame_headless

__all__ = ["VirtualJoystick", "VirtualJoystickError", "load_pygame_sdl"]

_JOYSTICK_TYPE_UNKNOWN = 0  # a plain joystick: SDL starts every axis centred
_AXIS_MAX = 32767


class VirtualJoystickError(RuntimeError):
    """The SDL in use has no virtual joysticks, or attaching one failed."""


def _configure(sdl: ctypes.CDLL) -> ctypes.CDLL:
    c_int, c_void_p = ctypes.c_int, ctypes.c_void_p
    sdl.SDL_GetError.restype = ctypes.c_char_p
    sdl.SDL_JoystickAttachVirtual.argtypes = [c_int, c_int, c_int, c_int]
    sdl.SDL_JoystickAttachVirtual.restype = c_int
    sdl.SDL_JoystickDetachVirtual.argtypes = [c_int]
    sdl.SDL_JoystickDetachVirtual.restype = c_int
    sdl.SDL_JoystickOpen.argtypes = [c_int]
    sdl.SDL_JoystickOpen.restype = c_void_p
    sdl.SDL_JoystickClose.argtypes = [c_void_p]
    sdl.SDL_JoystickClose.restype = None
    sdl.SDL_JoystickInstanceID.argtypes = [c_void_p]
    sdl.SDL_JoystickInstanceID.restype = ctypes.c_int32
    sdl.SDL_JoystickGetDeviceInstanceID.argtypes = [c_int]
    sdl.SDL_JoystickGetDeviceInstanceID.restype = ctypes.c_int32
    sdl.SDL_NumJoysticks.restype = c_int
    sdl.SDL_JoystickSetVirtualAxis.argtypes = [c_void_p, c_int, ctypes.c_int16]
    sdl.SDL_JoystickSetVirtualAxis.restype = c_int
    sdl.SDL_JoystickSetVirtualButton.argtypes = [c_void_p, c_int, ctypes.c_uint8]
    sdl.SDL_JoystickSetVirtualButton.restype = c_int
    return sdl


def load_pygame_sdl() -> ctypes.CDLL:
    """The SDL2 library pygame itself uses (initialising pygame's joystick first)."""
    pygame = init_pygame_headless()
    libs = os.path.join(os.path.dirname(os.path.dirname(pygame.__file__)), "pygame.libs")
    bundled = sorted(glob.glob(os.path.join(libs, "libSDL2-2*.so*")))
    path = bundled[0] if bundled else ctypes.util.find_library("SDL2")
    if path is None:
        raise VirtualJoystickError("cannot find the SDL2 library pygame uses")
    sdl = _configure(ctypes.CDLL(path))
    if not hasattr(sdl, "SDL_JoystickAttachVirtual"):
        raise VirtualJoystickError(f"{path} is older than SDL 2.0.14: no virtual joysticks")
    return sdl


class VirtualJoystick:
    """A software gamepad with ``n_axes`` axes and ``n_buttons`` buttons (context manager)."""

    def __init__(self, n_axes: int = 6, n_buttons: int = 12) -> None:
        self._sdl = load_pygame_sdl()
        self.n_axes, self.n_buttons = n_axes, n_buttons
        index = self._sdl.SDL_JoystickAttachVirtual(_JOYSTICK_TYPE_UNKNOWN, n_axes, n_buttons, 0)
        if index < 0:
            raise VirtualJoystickError(f"SDL_JoystickAttachVirtual: {self._error()}")
        self._handle = self._sdl.SDL_JoystickOpen(index)
        if not self._handle:
            self._sdl.SDL_JoystickDetachVirtual(index)
            raise VirtualJoystickError(f"SDL_JoystickOpen: {self._error()}")
        self.instance_id = int(self._sdl.SDL_JoystickInstanceID(self._handle))
        for axis in range(n_axes):
            self.set_axis(axis, 0.0)

    def _error(self) -> str:
        message: bytes = self._sdl.SDL_GetError() or b""
        return message.decode(errors="replace") or "unknown SDL error"

    @property
    def device_index(self) -> int:
        """Its current device index (what ``pygame.joystick.Joystick(i)`` takes)."""
        for i in range(self._sdl.SDL_NumJoysticks()):
            if self._sdl.SDL_JoystickGetDeviceInstanceID(i) == self.instance_id:
                return i
        raise VirtualJoystickError("the virtual joystick is no longer attached")

    def set_axis(self, axis: int, value: float) -> None:
        """``value`` in [-1, 1] on SDL axis ``axis`` (SDL's sign: Y axes positive down)."""
        if self._handle is None:
            raise VirtualJoystickError("the virtual joystick is closed")
        raw = round(max(-1.0, min(1.0, value)) * _AXIS_MAX)
        if self._sdl.SDL_JoystickSetVirtualAxis(self._handle, axis, raw) < 0:
            raise VirtualJoystickError(f"SDL_JoystickSetVirtualAxis({axis}): {self._error()}")

    def set_button(self, button: int, pressed: bool) -> None:
        if self._handle is None:
            raise VirtualJoystickError("the virtual joystick is closed")
        if self._sdl.SDL_JoystickSetVirtualButton(self._handle, button, int(pressed)) < 0:
            raise VirtualJoystickError(f"SDL_JoystickSetVirtualButton({button}): {self._error()}")

    def set_sticks(
        self,
        forward: float = 0.0,
        right: float = 0.0,
        up: float = 0.0,
        yaw: float = 0.0,
        *,
        config: JoystickConfig | None = None,
        resume: bool | None = None,
    ) -> None:
        """Put pilot-frame deflections on the axes ``config`` maps (its inversions undone)."""
        c = config or JoystickConfig()
        for mapping, value in ((c.forward, forward), (c.right, right), (c.up, up), (c.yaw, yaw)):
            self.set_axis(mapping.axis, -value if mapping.invert else value)
        if resume is not None and c.resume_button is not None:
            self.set_button(c.resume_button, resume)

    def close(self) -> None:
        """Detach the device (pygame sees it unplugged at the next pump)."""
        if self._handle is None:
            return
        index = self.device_index
        self._sdl.SDL_JoystickClose(self._handle)
        self._handle = None
        self._sdl.SDL_JoystickDetachVirtual(index)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
