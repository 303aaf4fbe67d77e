"""The helipad marker family: where every fiducial sits, its art, and printable export.

Design (pad side P, one "cell" c = P / 7.5 of the big code):

* **The H is the long-range fiducial.** ArUco id 269 of ``DICT_4X4_1000``, turned 180°, has
  data bits that spell a white "H" on black. It fills 80 % of the pad (side 6c, centred, a
  white margin of 0.75c round it), so the pad reads from as far as any marker of its size
  can: a 4x4 code is the coarsest OpenCV offers (6 cells across with its border), which is
  what matters when the pad is only a couple of dozen pixels wide, far below or far ahead
  at a shallow angle. (The margin is not half a cell: then the pad's own outline, sampled
  as a 6x6 code, would read as the big code too.)
* **A small fiducial nests in the H's crossbar** (id 45, side 0.75c, centred at (0, c/2)),
  in white cells of the big code, with a quiet zone of one of its own cells; it adds under
  a third of black to the cells it touches, so the big code still reads. Some 8 cm on a
  0.8 m pad, it stays whole in the bottom camera's view below 0.3 m.
* **A tiny fiducial nests in the small one** (id 228, side = one cell of id 45, in its
  white 2x2 centre) for the last centimetres of the descent.
* **The landing box's four walls** (north +y, east +x, south -y, west -x) carry ids 199,
  528, 327 and 571 on their outer faces, for the forward camera on the approach, where
  the pad itself is foreshortened, or hidden when the camera is below the box top. The
  walls hang below the pad: a wall spans pad-frame z from -wall height to 0 (the box
  stands on the floor, the pad on its top).

All seven ids differ from one another by at least 7 bits under every rotation, and are
decoded with no error correction, so an id off by a bit is unknown rather than mistaken.
The layout records each fiducial's pose on the pad, so any one of them gives the pad's
centre and corners.

Pad frame: origin at the pad centre, x towards the art's right edge, y towards its top
edge, z out of the printed face (up when the pad lies flat). Fiducial corners follow
OpenCV's ArUco order: top-left, top-right, bottom-right, bottom-left of the marker itself.
"""

from __future__ import annotations

import functools
import struct
import zlib
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.defaults import DEFAULT_DPI, DEFAULT_PAD_SIZE_M, FACES

__all__ = [
    "BOX_HEIGHT_M",
    "BOX_PAD_SIZE_M",
    "DEFAULT_DPI",
    "DEFAULT_PAD_SIZE_M",
    "DICTIONARY_ID",
    "FACES",
    "Face",
    "Fiducial",
    "PadLayout",
    "box_layout",
    "default_box_layout",
    "helipad_layout",
    "marker_dictionary",
    "read_png_dpi",
    "render_face",
    "render_window",
    "wall_centre_pad_m",
    "write_marker",
]

DICTIONARY_ID = cv2.aruco.DICT_4X4_1000
# The landing box the service expects unless configured otherwise (``[marker]``), and the
# bundled SITL's: the pad as wide as the box top, the box this tall
BOX_PAD_SIZE_M = 0.5
BOX_HEIGHT_M = 0.3
LARGE_ID, SMALL_ID, TINY_ID = 269, 45, 228
WALL_IDS = {"north": 199, "east": 528, "south": 327, "west": 571}
_WALL_NORMALS = {"north": (0, 1, 0), "east": (1, 0, 0), "south": (0, -1, 0), "west": (-1, 0, 0)}
_INCH_M = 0.0254
# White margin round the big code, in its cells. Not 0.5: with half a cell, the pad's own
# outline, sampled as a 6x6 code, reads as the big code (7/6-cell samples still see black).
_MARGIN_CELLS = 0.75
# Marker-frame corners (x right, y up) of a unit square, in ArUco order TL, TR, BR, BL.
_UNIT_CORNERS = np.array([[-0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.5, -0.5, 0.0], [-0.5, -0.5, 0.0]])

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class Face:
    """A flat face of the landing box: its centre, in-plane axes and size, in the pad frame."""

    name: str
    centre_m: Vector3
    right: Vector3
    up: Vector3
    width_m: float
    height_m: float

    @property
    def normal(self) -> NDArray[np.float64]:
        return np.cross(np.array(self.right), np.array(self.up))

    def corners_m(self) -> NDArray[np.float64]:
        """The face's corners (4x3) in the pad frame: TL, TR, BR, BL as seen from outside."""
        c, r, u = np.array(self.centre_m), np.array(self.right), np.array(self.up)
        w, h = self.width_m / 2.0, self.height_m / 2.0
        return np.array(
            [c - w * r + h * u, c + w * r + h * u, c + w * r - h * u, c - w * r - h * u]
        )


@dataclass(frozen=True)
class Fiducial:
    """One square ArUco marker of the layout and its pose on the pad."""

    marker_id: int
    face: str
    side_m: float
    centre_m: Vector3
    rotation: Matrix3  # columns: the marker's x, y, z axes in the pad frame

    def corners_m(self) -> NDArray[np.float64]:
        """Marker corners (4x3) in the pad frame, in ArUco order."""
        rot = np.array(self.rotation, dtype=np.float64)
        corners = np.array(self.centre_m) + (self.side_m * _UNIT_CORNERS) @ rot.T
        return np.asarray(corners, dtype=np.float64)

    def object_points_m(self) -> NDArray[np.float64]:
        """Marker corners in its own frame, as SOLVEPNP_IPPE_SQUARE wants them."""
        return np.asarray(self.side_m * _UNIT_CORNERS, dtype=np.float64)


@dataclass(frozen=True)
class PadLayout:
    """The whole marker family: pad size, the box's faces and every fiducial's pose."""

    size_m: float
    wall_height_m: float
    faces: tuple[Face, ...]
    fiducials: tuple[Fiducial, ...]
    dictionary_id: int = DICTIONARY_ID

    def __post_init__(self) -> None:
        ids = [f.marker_id for f in self.fiducials]
        if len(set(ids)) != len(ids):
            raise ValueError(f"fiducial ids must be unique, got {ids}")

    @functools.cached_property
    def by_id(self) -> dict[int, Fiducial]:
        return {f.marker_id: f for f in self.fiducials}

    @functools.cached_property
    def corners_3d(self) -> dict[int, NDArray[np.float64]]:
        """Each fiducial's corners (4x3, pad frame, ArUco order); read-only arrays."""
        return {f.marker_id: _frozen(f.corners_m()) for f in self.fiducials}

    @functools.cached_property
    def corners_2d(self) -> dict[int, NDArray[np.float64]]:
        """Each fiducial's corners (4x2) in its face's plane: metres right and up of the
        face centre; the pad itself under key -1. Read-only arrays."""
        out = {f.marker_id: self.on_face(f.corners_m(), f.face) for f in self.fiducials}
        out[-1] = self.on_face(self.pad_corners_m(), "top")
        return {k: _frozen(v) for k, v in out.items()}

    def on_face(self, points_m: NDArray[np.float64], face: str) -> NDArray[np.float64]:
        """Pad-frame points (Nx3) in a face's plane coordinates (Nx2)."""
        spec = self.face(face)
        basis = np.column_stack([np.array(spec.right), np.array(spec.up)])
        return np.asarray((points_m - np.array(spec.centre_m)) @ basis, dtype=np.float64)

    def face(self, name: str) -> Face:
        for face in self.faces:
            if face.name == name:
                return face
        raise KeyError(f"no face {name!r}; faces are {[f.name for f in self.faces]}")

    def pad_corners_m(self) -> NDArray[np.float64]:
        """The pad's corners (4x3): art top-left, top-right, bottom-right, bottom-left."""
        return self.face("top").corners_m()


def helipad_layout(
    size_m: float = DEFAULT_PAD_SIZE_M, wall_height_fraction: float = 0.35
) -> PadLayout:
    """The helipad family for a pad of side ``size_m`` (see the module docstring)."""
    if not size_m > 0.0:
        raise ValueError(f"size_m must be positive, got {size_m}")
    if not 0.1 <= wall_height_fraction <= 1.0:
        raise ValueError(f"wall_height_fraction must be in [0.1, 1], got {wall_height_fraction}")
    cell = size_m / (6.0 + 2.0 * _MARGIN_CELLS)
    wall_h = wall_height_fraction * size_m
    flip = ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0))
    ident = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    top = Face("top", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), size_m, size_m)
    faces = [top]
    fiducials = [
        Fiducial(LARGE_ID, "top", 6.0 * cell, (0.0, 0.0, 0.0), flip),
        Fiducial(SMALL_ID, "top", 0.75 * cell, (0.0, 0.5 * cell, 0.0), ident),
        Fiducial(TINY_ID, "top", 0.125 * cell, (0.0, 0.5 * cell, 0.0), ident),
    ]
    for name, normal in _WALL_NORMALS.items():
        n = np.array(normal, dtype=np.float64)
        up = np.array([0.0, 0.0, 1.0])
        right = np.cross(up, n)
        centre = n * size_m / 2.0 - up * wall_h / 2.0  # the box's side, below the top
        faces.append(Face(name, _vec(centre), _vec(right), _vec(up), size_m, wall_h))
        rotation = np.column_stack([right, up, n])
        fiducials.append(
            Fiducial(WALL_IDS[name], name, wall_h * 6.0 / 7.5, _vec(centre), _mat(rotation))
        )
    return PadLayout(size_m, wall_h, tuple(faces), tuple(fiducials))


def wall_centre_pad_m(
    normal: NDArray[np.float64], box_size_m: tuple[float, float], height_m: float
) -> NDArray[np.float64]:
    """Centre (pad frame) of the box side with this outward normal; the box's (x, y) size."""
    half_depth = box_size_m[0] / 2 if abs(normal[0]) > 0.5 else box_size_m[1] / 2
    return np.asarray(normal * half_depth - np.array([0.0, 0.0, height_m / 2]))


def box_layout(pad_size_m: float, box_size_m: tuple[float, float], height_m: float) -> PadLayout:
    """The marker layout of a pad ``pad_size_m`` wide on a box of pad-frame (x, y) size
    ``box_size_m`` and ``height_m`` tall, its wall markers centred on the box's sides."""
    fraction = min(1.0, max(0.1, height_m / pad_size_m))
    layout = helipad_layout(pad_size_m, fraction)
    faces, moved = [], {}
    for face in layout.faces:
        if face.name in _WALL_NORMALS:
            normal = np.cross(np.array(face.right), np.array(face.up))
            centre = wall_centre_pad_m(normal, box_size_m, height_m)
            moved[face.name] = centre - np.array(face.centre_m)
            face = replace(face, centre_m=_vec(centre))
        faces.append(face)
    fiducials = [
        replace(f, centre_m=_vec(np.array(f.centre_m) + moved[f.face])) if f.face in moved else f
        for f in layout.fiducials
    ]
    return replace(layout, faces=tuple(faces), fiducials=tuple(fiducials))


def default_box_layout(
    pad_size_m: float = BOX_PAD_SIZE_M, height_m: float = BOX_HEIGHT_M
) -> PadLayout:
    """The layout of a pad ``pad_size_m`` wide on a box as wide and ``height_m`` tall."""
    return box_layout(pad_size_m, (pad_size_m, pad_size_m), height_m)


def marker_dictionary(layout: PadLayout | None = None) -> cv2.aruco.Dictionary:
    """The OpenCV dictionary every fiducial of the layout comes from."""
    dictionary_id = DICTIONARY_ID if layout is None else layout.dictionary_id
    return cv2.aruco.getPredefinedDictionary(dictionary_id)


@functools.lru_cache(maxsize=12)
def render_face(
    layout: PadLayout, face: str = "top", px_per_m: float = 1000.0
) -> NDArray[np.uint8]:
    """The art of one face as a greyscale image (white 255, black 0), read-only and cached.

    The top face is the pad; a wall face spans the pad's side by the wall height. Fiducials
    are painted largest first, each on a white square one of its cells wider all round.
    """
    spec = layout.face(face)
    width = max(1, round(spec.width_m * px_per_m))
    height = max(1, round(spec.height_m * px_per_m))
    art, _ = render_window(layout, face, (0, 0), (width, height), px_per_m)
    art.flags.writeable = False
    return art


def render_window(
    layout: PadLayout,
    face: str,
    origin_px: tuple[int, int],
    size_px: tuple[int, int],
    px_per_m: float,
) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """A window onto a face's art at ``px_per_m``, and where the window lies on the face.

    ``origin_px`` is the window's top-left pixel in the whole face's art at that
    resolution (it may be negative or beyond the face: such pixels are False in the mask).
    """
    spec = layout.face(face)
    (u0, v0), (w, h) = origin_px, size_px
    art = np.full((h, w), 255, dtype=np.uint8)
    dictionary = marker_dictionary(layout)
    on_face = sorted((f for f in layout.fiducials if f.face == face), key=lambda f: -f.side_m)
    for fid in on_face:
        u, v, quarter_turns = _place_on_face(spec, fid)
        u, v = u - u0 / px_per_m, v - v0 / px_per_m
        _paint_square(art, u, v, fid.side_m * 8.0 / 6.0, px_per_m, None)
        bits = np.asarray(cv2.aruco.generateImageMarker(dictionary, fid.marker_id, 6), np.uint8)
        _paint_square(art, u, v, fid.side_m, px_per_m, np.rot90(bits, quarter_turns))
    inside = np.zeros((h, w), dtype=np.bool_)
    face_w, face_h = round(spec.width_m * px_per_m), round(spec.height_m * px_per_m)
    inside[max(0, -v0) : max(0, face_h - v0), max(0, -u0) : max(0, face_w - u0)] = True
    art[~inside] = 0
    return art, inside


def write_marker(
    path: str | Path,
    size_m: float = DEFAULT_PAD_SIZE_M,
    dpi: float = DEFAULT_DPI,
    face: str = "top",
    wall_height_m: float | None = None,
) -> Path:
    """Write printable art of one face at true scale to a .png or .pdf file: of
    :func:`helipad_layout`, or with ``wall_height_m`` of the pad on a box that tall
    (:func:`default_box_layout`, the daemon's and the SITL's marker).

    PNG files carry the resolution in their pHYs chunk (and a tEXt note); a PDF page is
    exactly the face's size, with the image at ``dpi`` and the DPI in the document info.
    """
    out = Path(path)
    if not 10.0 <= dpi <= 2400.0:
        raise ValueError(f"dpi must be in [10, 2400], got {dpi}")
    layout = (
        helipad_layout(size_m)
        if wall_height_m is None
        else default_box_layout(size_m, wall_height_m)
    )
    art = np.ascontiguousarray(render_face(layout, face, dpi / _INCH_M))
    note = (
        f"helipad-gcs marker, face {face}, pad {size_m:g} m, {dpi:g} dpi, "
        f"ArUco DICT_4X4_1000 ids {[f.marker_id for f in layout.fiducials if f.face == face]}"
    )
    suffix = out.suffix.lower()
    if suffix == ".png":
        out.write_bytes(_png_bytes(art, dpi, note))
    elif suffix == ".pdf":
        out.write_bytes(_pdf_bytes(art, dpi, note))
    else:
        raise ValueError(f"{out}: marker files must end in .png or .pdf")
    return out


def read_png_dpi(path: str | Path) -> tuple[float, float] | None:
    """The (x, y) resolution a PNG file's pHYs chunk records, in dots per inch, if any."""
    data = Path(path).read_bytes()
    pos = 8
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        if kind == b"pHYs" and length == 9:
            x, y, unit = struct.unpack(">IIB", data[pos + 8 : pos + 17])
            return (x * _INCH_M, y * _INCH_M) if unit == 1 else None
        if kind == b"IDAT":
            return None
        pos += 12 + length
    return None


def _place_on_face(face: Face, fid: Fiducial) -> tuple[float, float, int]:
    """Fiducial centre in metres from the face's top-left corner (x right, y down), and
    its quarter turns (counter-clockwise) on the face."""
    rel = np.array(fid.centre_m) - np.array(face.centre_m)
    right, up = np.array(face.right), np.array(face.up)
    x_axis = np.array(fid.rotation)[:, 0]
    angle = np.degrees(np.arctan2(x_axis @ up, x_axis @ right))
    turns = round(angle / 90.0)
    if (
        abs(angle - 90.0 * turns) > 1e-6
        or abs(np.array(fid.rotation)[:, 2] @ face.normal - 1) > 1e-6
    ):
        raise ValueError(f"fiducial {fid.marker_id} does not lie square on face {face.name}")
    u = float(rel @ right) + face.width_m / 2.0
    v = face.height_m / 2.0 - float(rel @ up)
    return u, v, turns % 4


def _paint_square(
    art: NDArray[np.uint8],
    u_m: float,
    v_m: float,
    side_m: float,
    px_per_m: float,
    image: NDArray[np.uint8] | None,
) -> None:
    """Paint a square centred at (u, v) metres from the top-left corner (v down)."""
    x0, x1 = round((u_m - side_m / 2) * px_per_m), round((u_m + side_m / 2) * px_per_m)
    y0, y1 = round((v_m - side_m / 2) * px_per_m), round((v_m + side_m / 2) * px_per_m)
    if x1 <= x0 or y1 <= y0:
        return
    h, w = art.shape
    cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if cx1 <= cx0 or cy1 <= cy0:
        return
    if image is None:
        art[cy0:cy1, cx0:cx1] = 255
        return
    # only the part inside the window: the square may be far larger than the window (a
    # thin window rendered at a high resolution); nearest-exact resampling is separable,
    # so OpenCV's own index maps for the whole square, cut to the window, give its pixels
    cols = _nearest_exact_index(image.shape[1], x1 - x0, across=True)[cx0 - x0 : cx1 - x0]
    rows = _nearest_exact_index(image.shape[0], y1 - y0, across=False)[cy0 - y0 : cy1 - y0]
    art[cy0:cy1, cx0:cx1] = image[np.ix_(rows, cols)]


def _nearest_exact_index(n: int, size: int, across: bool) -> NDArray[np.intp]:
    """The source index of each of ``size`` columns (``across``) or rows when ``n`` are
    resized to ``size`` with ``cv2.INTER_NEAREST_EXACT``."""
    ramp = np.arange(n, dtype=np.uint16).reshape((1, n) if across else (n, 1))
    dsize = (size, 1) if across else (1, size)
    mapped = cv2.resize(ramp, dsize, interpolation=cv2.INTER_NEAREST_EXACT)
    return np.asarray(mapped, dtype=np.intp).reshape(-1)


def _png_bytes(art: NDArray[np.uint8], dpi: float, note: str) -> bytes:
    ok, encoded = cv2.imencode(".png", art, [cv2.IMWRITE_PNG_BILEVEL, 1])
    if not ok:
        raise RuntimeError("OpenCV could not encode the marker as PNG")
    png = encoded.tobytes()
    ppm = round(dpi / _INCH_M)
    phys = _png_chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1))
    text = _png_chunk(b"tEXt", b"Description\x00" + note.encode("latin-1"))
    ihdr_end = 8 + 12 + 13  # signature, then IHDR (length, type, 13 data bytes, crc)
    return png[:ihdr_end] + phys + text + png[ihdr_end:]


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(kind + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def _pdf_bytes(art: NDArray[np.uint8], dpi: float, note: str) -> bytes:
    """A one-page PDF, the page exactly the art's size at ``dpi``, the art as a grey image."""
    h, w = art.shape
    page_w, page_h = w / dpi * 72.0, h / dpi * 72.0  # PDF user units are 1/72 inch
    image = zlib.compress(art.tobytes(), 9)
    content = f"q {page_w:.4f} 0 0 {page_h:.4f} 0 0 cm /Im0 Do Q".encode()
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {page_w:.4f} {page_h:.4f}] "
        "/Resources << /XObject << /Im0 4 0 R >> >> /Contents 5 0 R >>".encode(),
        f"<< /Type /XObject /Subtype /Image /Width {w} /Height {h} /ColorSpace /DeviceGray "
        f"/BitsPerComponent 8 /Filter /FlateDecode /Length {len(image)} >>\nstream\n".encode()
        + image
        + b"\nendstream",
        f"<< /Length {len(content)} >>\nstream\n".encode() + content + b"\nendstream",
        f"<< /Title (helipad marker) /Subject ({note}) /Keywords (dpi={dpi:g}) >>".encode(),
    ]
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for number, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += f"{number} 0 obj\n".encode() + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode()
    out += b"".join(f"{off:010d} 00000 n \n".encode() for off in offsets)
    out += f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R /Info 6 0 R >>\n".encode()
    out += f"startxref\n{xref}\n%%EOF\n".encode()
    return bytes(out)


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a.flags.writeable = False
    return a


def _vec(v: NDArray[np.float64]) -> Vector3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _mat(m: NDArray[np.float64]) -> Matrix3:
    return (_vec(m[0]), _vec(m[1]), _vec(m[2]))
