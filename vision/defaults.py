"""Plain values of the vision package that need neither OpenCV nor numpy.

The command-line parsers show them in ``--help`` (``helipad marker``, ``calibrate``,
``vision eval``) without loading OpenCV; :mod:`vision.marker`, :mod:`vision.calibrate`
and :mod:`vision.evalset` export them as their own.
"""

from __future__ import annotations

__all__ = ["BOARDS", "DEFAULT_DPI", "DEFAULT_FRAMES", "DEFAULT_PAD_SIZE_M", "FACES"]

DEFAULT_PAD_SIZE_M = 0.8  # the printed pad's side, m
DEFAULT_DPI = 150.0  # print resolution of the marker art
FACES = ("top", "north", "east", "south", "west")  # the pad, and the landing box's walls
BOARDS = ("chessboard", "charuco")  # calibration targets
DEFAULT_FRAMES = 2000  # frames in the rendered evaluation set
