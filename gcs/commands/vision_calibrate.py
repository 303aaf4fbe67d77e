"""``helipad calibrate``: camera intrinsics and lens distortion from views of a board.

Board sizes count the printed squares (a 10x7-square chessboard has 9x6 inner corners).
Images without the board are skipped and listed; a missing or corrupt image, images of
different sizes, or too few usable views stop the command with one line and status 2.
The calibration file (OpenCV FileStorage; YAML or JSON by the extension of --out) is
written only when calibration succeeds, and replaces any old one at once.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.args import positive_int
from gcs.commands.vision import positive_float, quiet_opencv
from gcs.errors import UsageError
from gcs.output import write_atomically
from vision.defaults import BOARDS

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from vision.calibrate import BoardSpec, BoardView, CalibrationResult

__all__ = ["calibrate", "register"]

_OUT_SUFFIXES = (".yaml", ".yml", ".json", ".xml")


def register(sub: Any) -> None:
    p = sub.add_parser(
        "calibrate",
        help=help_of("calibrate"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="views of the board")
    p.add_argument("--board", choices=BOARDS, required=True, help="the calibration target")
    p.add_argument("--rows", type=positive_int, default=None, help="squares down (7; ChArUco 5)")
    p.add_argument("--cols", type=positive_int, default=None, help="squares across (10; ChArUco 7)")
    p.add_argument("--square-m", type=positive_float, default=None, help="square side (0.025 m)")
    p.add_argument("--marker-m", type=positive_float, default=None, help="ChArUco marker side")
    p.add_argument("--dictionary", default="DICT_5X5_100", help="ChArUco markers' dictionary")
    p.add_argument("--min-images", type=positive_int, default=5, help="usable views needed")
    p.add_argument("--out", default="camera.yaml", help="calibration file (.yaml/.yml/.json/.xml)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(handler=calibrate)


def calibrate(args: argparse.Namespace) -> int:
    from vision.calibrate import calibrate_views
    from vision.camera import CalibrationError, write_calibration

    quiet_opencv()
    board = _board(args)
    out = Path(args.out)
    if out.suffix.lower() not in _OUT_SUFFIXES:
        raise UsageError(f"--out must end in one of {', '.join(_OUT_SUFFIXES)}, got {out}")
    views, unusable, size = _find_boards([Path(p) for p in args.images], board)
    if not views:
        raise UsageError(f"no {_describe(board)} found in any of the {len(unusable)} image(s)")
    try:
        result = calibrate_views(views, size, unusable, args.min_images, out.stem)
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    write_atomically(out, lambda tmp: write_calibration(tmp, result.camera, result.rms_px))
    if args.json:
        print(json.dumps(_as_dict(result, out)))
    else:
        _print(result, out)
    return 0


def _board(args: argparse.Namespace) -> BoardSpec:
    from vision.calibrate import BoardSpec

    charuco = args.board == "charuco"
    try:
        return BoardSpec(
            kind=args.board,
            rows=args.rows if args.rows is not None else (5 if charuco else 7),
            cols=args.cols if args.cols is not None else (7 if charuco else 10),
            square_m=args.square_m if args.square_m is not None else (0.04 if charuco else 0.025),
            marker_m=args.marker_m,
            dictionary=args.dictionary,
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _describe(board: BoardSpec) -> str:
    nx, ny = board.inner_corners
    if board.kind == "chessboard":
        return f"{board.cols}x{board.rows}-square chessboard ({nx}x{ny} inner corners)"
    return f"{board.cols}x{board.rows}-square ChArUco board ({board.dictionary})"


def _find_boards(
    paths: list[Path], board: BoardSpec
) -> tuple[list[BoardView], list[str], tuple[int, int]]:
    from vision.calibrate import find_board

    views: list[BoardView] = []
    unusable: list[str] = []
    size: tuple[int, int] | None = None
    for path in paths:
        image = _read(path)
        here = (image.shape[1], image.shape[0])
        if size is not None and here != size:
            raise UsageError(
                f"{path} is {here[0]}x{here[1]} but the first image is {size[0]}x{size[1]}: "
                "calibrate one camera at one image size"
            )
        size = here
        view = find_board(image, board, str(path))
        if view is None:
            unusable.append(str(path))
        else:
            views.append(view)
    assert size is not None
    return views, unusable, size


def _read(path: Path) -> NDArray[np.uint8]:
    import cv2
    import numpy as np

    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise UsageError(f"{path}: not a readable image (corrupt, truncated or unsupported)")
    return np.asarray(image, dtype=np.uint8)


def _as_dict(result: CalibrationResult, out: Path) -> dict[str, Any]:
    cam = result.camera
    return {
        "rms_reprojection_error_px": round(result.rms_px, 4),
        "images_used": len(result.used),
        "images_unusable": list(result.unusable),
        "image_size": [cam.width_px, cam.height_px],
        "fx_px": cam.fx_px,
        "fy_px": cam.fy_px,
        "cx_px": cam.cx_px,
        "cy_px": cam.cy_px,
        "dist_coeffs": list(cam.dist_coeffs),
        "out": str(out),
    }


def _print(result: CalibrationResult, out: Path) -> None:
    cam = result.camera
    total = len(result.used) + len(result.unusable)
    print(
        f"RMS reprojection error {result.rms_px:.3f} px over {len(result.used)} of {total} "
        "images" + (f" (no board in: {', '.join(result.unusable)})" if result.unusable else "")
    )
    print(
        f"{cam.width_px}x{cam.height_px}: fx {cam.fx_px:.2f} fy {cam.fy_px:.2f} px, "
        f"centre ({cam.cx_px:.2f}, {cam.cy_px:.2f}), distortion "
        + ", ".join(f"{c:+.4f}" for c in cam.dist_coeffs)
    )
    print(f"wrote {out}")
