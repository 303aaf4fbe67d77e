"""``helipad detect``: find the helipad in images and videos, one JSON object per frame.

Images (read with ``cv2.imread``) are searched each on its own; the frames of a video (read
with ``cv2.VideoCapture``) are tracked from one to the next. Every input is opened and
checked before any is searched, so a missing, unreadable or corrupt file, or a camera
file that does not fit the frames, stops the command with one line and exit status 2
before anything is printed; annotated frames are written to their folder only when every
input has been searched.

confidence (0 to 1) says how cleanly the pad was seen; it is not a probability. It is
the found fiducials' mean decoding score (OpenCV's ArUco certainty of the bits, capped by
how well each code's surroundings match the printed art), divided by 1 + the layout fit's
RMS error (in 1/24 of a fiducial's side, so resolution does not matter), scaled down for
fiducials under 24 px across, and halved when only walls placed the pad without a camera
calibration. A sharp print seen straight on scores about 0.9; below 0.3 the fit or the decoding is
poor. Each fiducial must score 0.5 to count.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.vision import add_marker_flags, marker_section, quiet_opencv
from gcs.errors import UsageError
from gcs.output import staged_output

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray
    from rich.table import Table

    from vision.camera import CameraModel
    from vision.marker import PadLayout

__all__ = ["IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "Source", "detect", "open_sources", "register"]

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".jpe", ".bmp", ".dib", ".tif", ".tiff", ".webp", ".pgm", ".ppm"}
    | {".pbm", ".pnm", ".pfm", ".jp2", ".exr", ".hdr", ".sr", ".ras", ".pxm"}
)
VIDEO_SUFFIXES = frozenset(
    {".avi", ".mp4", ".m4v", ".mkv", ".mov", ".mpg", ".mpeg", ".webm", ".wmv", ".mjpeg", ".mjpg"}
)


@dataclass(frozen=True)
class Source:
    """One input: an image or a video, checked readable, and its frame size."""

    path: Path
    video: bool
    size: tuple[int, int]  # width, height of its (first) frame


def register(sub: Any) -> None:
    p = sub.add_parser(
        "detect",
        help=help_of("detect"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="IMAGE_OR_VIDEO", help="image or video files")
    p.add_argument(
        "--camera",
        default=None,
        metavar="FILE",
        help="OpenCV calibration file (.yaml/.yml/.json/.xml): adds the pad's pose and distance",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object per frame")
    p.add_argument(
        "--annotate", default=None, metavar="DIR", help="write each frame, annotated, to DIR"
    )
    p.add_argument(
        "--no-track",
        action="store_true",
        help="search each video frame on its own instead of tracking the pad between frames",
    )
    add_marker_flags(p)
    p.set_defaults(handler=detect)


def detect(args: argparse.Namespace) -> int:
    from rich.console import Console

    from vision.marker import default_box_layout

    quiet_opencv()
    marker = marker_section(args)
    layout = default_box_layout(marker.pad_size_m, marker.wall_height_m)
    camera = _camera(args.camera)
    sources = open_sources([Path(p) for p in args.inputs], camera)
    annotate = Path(args.annotate) if args.annotate else None
    records: list[dict[str, Any]] = []
    with _annotations(annotate) as stage:
        for source in sources:
            for record in _search(source, camera, layout, stage, track=not args.no_track):
                records.append(record)
                _report(record, args.json)
    if not args.json:
        Console().print(_summary(records))
    if annotate is not None:
        Console(stderr=args.json).print(f"annotated frames in {annotate}")
    return 0


def _camera(path: str | None) -> CameraModel | None:
    from vision.camera import CalibrationError, read_calibration

    if path is None:
        return None
    try:
        return read_calibration(path)
    except CalibrationError as exc:
        raise UsageError(f"--camera: {' '.join(str(exc).split())}") from None


def open_sources(paths: list[Path], camera: CameraModel | None) -> list[Source]:
    """Check every input before any is searched; raise UsageError naming the bad one."""
    sources = []
    for path in paths:
        if not path.exists():
            raise UsageError(f"{path}: no such file")
        if not path.is_file():
            raise UsageError(f"{path}: not a file")
        source = _open(path)
        if camera is not None:
            try:
                camera.scaled_to(*source.size)
            except ValueError as exc:
                raise UsageError(f"{path} ({source.size[0]}x{source.size[1]}): {exc}") from None
        sources.append(source)
    return sources


def _open(path: Path) -> Source:
    import cv2

    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is not None:
            return Source(path, False, (image.shape[1], image.shape[0]))
        if suffix in IMAGE_SUFFIXES:
            raise UsageError(f"{path}: not a readable image (corrupt, truncated or unsupported)")
    first = next(_video_frames(path), None)
    if first is None:
        kind = "video" if suffix in VIDEO_SUFFIXES else "image or video"
        raise UsageError(f"{path}: not a readable {kind} (OpenCV could not decode a frame)")
    return Source(path, True, (first.shape[1], first.shape[0]))


def _video_frames(path: Path) -> Iterator[NDArray[np.uint8]]:
    import cv2
    import numpy as np

    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            return
        while True:
            ok, frame = capture.read()
            if not ok or frame is None:
                return
            yield np.asarray(frame, dtype=np.uint8)
    finally:
        capture.release()


def _frames(source: Source) -> Iterator[NDArray[np.uint8]]:
    import cv2
    import numpy as np

    if source.video:
        yield from _video_frames(source.path)
        return
    image = cv2.imread(str(source.path), cv2.IMREAD_COLOR)
    if image is None:  # it was readable a moment ago
        raise UsageError(f"{source.path}: could not be read again")
    yield np.asarray(image, dtype=np.uint8)


def _search(
    source: Source,
    camera: CameraModel | None,
    layout: PadLayout,
    stage: Path | None,
    track: bool,
) -> Iterator[dict[str, Any]]:
    import cv2

    from vision.detect import PadDetector, detection_to_dict, draw_detection

    detector = PadDetector(layout, camera)
    for index, frame in enumerate(_frames(source)):
        try:
            det = detector.update(frame) if source.video and track else detector.detect(frame)
        except ValueError as exc:
            raise UsageError(f"{source.path} frame {index}: {exc}") from None
        if stage is not None:
            name = _frame_name(source, index)
            if not cv2.imwrite(str(stage / name), draw_detection(frame, det)):
                raise UsageError(f"could not write the annotated frame {name}")
        yield {"source": str(source.path), **detection_to_dict(det, index)}


def _frame_name(source: Source, index: int) -> str:
    stem = source.path.stem
    return f"{stem}-{index:05d}.png" if source.video else f"{stem}.png"


@contextlib.contextmanager
def _annotations(folder: Path | None) -> Iterator[Path | None]:
    if folder is None:
        yield None
        return
    with staged_output(folder) as stage:
        yield stage


def _report(record: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(record), flush=True)
        return
    where = f"{record['source']} #{record['frame']}"
    if not record["found"]:
        print(f"{where}: no pad")
        return
    cx, cy = record["center_px"]
    line = (
        f"{where}: pad at ({cx:.1f}, {cy:.1f}) px, ids {', '.join(map(str, record['ids']))}, "
        f"offset ({record['offset'][0]:+.3f}, {record['offset'][1]:+.3f}), "
        f"confidence {record['confidence']:.2f}"
    )
    if "pose" in record:
        line += f", {record['pose']['distance_m']:.2f} m away"
    print(line)


def _summary(records: list[dict[str, Any]]) -> Table:
    from rich.table import Table

    table = Table(title="helipad detection")
    for col in ("input", "frames", "found", "mean confidence (0-1, see --help)"):
        table.add_column(col, justify="left" if col == "input" else "right")
    by_source: dict[str, list[dict[str, Any]]] = {}
    for record in records:
        by_source.setdefault(record["source"], []).append(record)
    for name, rows in by_source.items():
        found = [r for r in rows if r["found"]]
        mean = sum(r["confidence"] for r in found) / len(found) if found else None
        table.add_row(name, str(len(rows)), str(len(found)), "—" if mean is None else f"{mean:.2f}")
    return table
