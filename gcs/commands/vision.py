"""``helipad marker``, ``detect``, ``calibrate`` and ``vision eval``: the helipad's vision.

helipad marker    [--size-m S] [--wall-height-m H] [--config FILE] [--out FILE.png|FILE.pdf]
                  [--dpi N] [--face FACE]
helipad detect    IMAGE_OR_VIDEO… [--camera FILE] [--config FILE] [--json] [--annotate DIR]
helipad calibrate IMAGES… --board chessboard|charuco [--rows R --cols C --square-m S]
                  [--out FILE.yaml|.json]
helipad vision eval [--frames N] [--seed S] [--json] [--out DIR] [--workers N]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from gcs.commands import help_of
from gcs.commands.config import add_config_argument, config_path, effective_config
from gcs.errors import UsageError
from gcs.output import write_atomically
from vision.defaults import DEFAULT_DPI, FACES

__all__ = ["add_marker_flags", "marker_section", "positive_float", "quiet_opencv", "register"]

_INCH_M = 0.0254
_MAX_MARKER_PX = 20_000  # a side this long is a 400-megapixel image already


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def quiet_opencv() -> None:
    """Silence OpenCV's and FFmpeg's own messages on stderr: a file that will not decode
    is reported by the command, in one line."""
    import cv2

    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # read when FFmpeg first loads
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)


def register(sub: Any) -> None:
    """Add ``helipad marker``, ``detect``, ``calibrate`` and ``vision …`` to the CLI."""
    from gcs.commands import vision_calibrate, vision_detect, vision_eval

    marker_p = sub.add_parser(
        "marker",
        help=help_of("marker"),
        description="Write one face of the helipad marker family (the pad, or a landing-box "
        "wall) at true scale; the resolution is recorded in the file. By default the marker "
        "the daemon and the SITL look for: the config's [marker] pad_size_m and "
        "wall_height_m (helipad config show).",
    )
    add_marker_flags(marker_p)
    marker_p.add_argument(
        "--out", default=None, help="FILE.png or FILE.pdf (default: named after the face)"
    )
    marker_p.add_argument(
        "--dpi", type=positive_float, default=DEFAULT_DPI, help="print resolution"
    )
    marker_p.add_argument("--face", choices=FACES, default="top", help="the pad (top) or a wall")
    marker_p.set_defaults(handler=_marker)
    vision_detect.register(sub)
    vision_calibrate.register(sub)
    vis = sub.add_parser(
        "vision",
        help=help_of("vision"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    vsub = vis.add_subparsers(dest="vision_command", metavar="ACTION")
    vsub.required = True
    vision_eval.register(vsub)


def add_marker_flags(p: argparse.ArgumentParser) -> None:
    """``--size-m``, ``--wall-height-m`` and ``--config``: the marker, by default the
    config's (what the daemon and the SITL look for); see :func:`marker_section`."""
    p.add_argument(
        "--size-m",
        type=positive_float,
        default=None,
        help="pad side in metres (default: config marker.pad_size_m)",
    )
    p.add_argument(
        "--wall-height-m",
        type=positive_float,
        default=None,
        help="height of the box walls under the pad, m (default: config marker.wall_height_m)",
    )
    add_config_argument(p)


def marker_section(args: argparse.Namespace) -> Any:
    """The config's [marker] section with ``--size-m`` / ``--wall-height-m`` over it: the
    marker a command prints or looks for. A ``--size-m`` alone keeps the configured box's
    proportions (its walls scale with the pad)."""
    path = config_path(args.config)
    size, wall = args.size_m, args.wall_height_m
    if size is not None and wall is None:
        configured = effective_config(path).marker
        wall = size * configured.wall_height_m / configured.pad_size_m
    overrides = {"marker.pad_size_m": size, "marker.wall_height_m": wall}
    flags = {"marker.pad_size_m": "--size-m", "marker.wall_height_m": "--wall-height-m"}
    return effective_config(path, overrides, flags).marker


def _marker(args: argparse.Namespace) -> int:
    from vision.marker import default_box_layout, write_marker

    marker = marker_section(args)
    size, wall = marker.pad_size_m, marker.wall_height_m
    dpi, face = args.dpi, args.face
    out = Path(args.out) if args.out else Path(f"helipad-marker-{face}-{size:g}m.png")
    if out.suffix.lower() not in (".png", ".pdf"):
        raise UsageError(f"--out must end in .png or .pdf, got {out}")
    if not 10.0 <= dpi <= 2400.0:
        raise UsageError(f"--dpi must be in [10, 2400], got {dpi:g}")
    layout = default_box_layout(size, wall)
    spec = layout.face(face)
    width_px, height_px = (round(m / _INCH_M * dpi) for m in (spec.width_m, spec.height_m))
    if max(width_px, height_px) > _MAX_MARKER_PX:
        raise UsageError(
            f"a {spec.width_m:g} m face at {dpi:g} dpi is {width_px} px wide (limit "
            f"{_MAX_MARKER_PX}); lower --dpi"
        )
    write_atomically(out, lambda tmp: write_marker(tmp, size, dpi, face, wall_height_m=wall))
    ids = ", ".join(str(f.marker_id) for f in layout.fiducials if f.face == face)
    print(
        f"wrote {out}: {face} face of a {size:g} m pad, {spec.width_m:g} x {spec.height_m:g} m, "
        f"{width_px} x {height_px} px at {dpi:g} dpi; ArUco DICT_4X4_1000 ids {ids}. "
        "Print at 100 % (no fit-to-page) and check a side with a ruler."
    )
    return 0
