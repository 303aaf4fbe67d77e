"""The marker family: layout geometry, the art, and printable export at true scale."""

from __future__ import annotations

import itertools
import re
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from vision.fiducials import FiducialSearch
from vision.marker import (
    DICTIONARY_ID,
    FACES,
    helipad_layout,
    marker_dictionary,
    read_png_dpi,
    render_face,
    write_marker,
)

LAYOUT = helipad_layout(0.8)


def _bits(marker_id: int) -> np.ndarray:
    img = cv2.aruco.generateImageMarker(marker_dictionary(), marker_id, 6)
    return (img[1:-1, 1:-1] > 0).astype(int)


def test_layout_ids_are_distinct_codes_of_one_dictionary() -> None:
    ids = [f.marker_id for f in LAYOUT.fiducials]
    assert len(ids) == len(set(ids)) == 7
    assert LAYOUT.dictionary_id == DICTIONARY_ID == cv2.aruco.DICT_4X4_1000
    assert {f.face for f in LAYOUT.fiducials} == set(FACES)
    for a, b in itertools.combinations(ids, 2):
        distance = min(int((np.rot90(_bits(a), k) != _bits(b)).sum()) for k in range(4))
        assert distance >= 7, (a, b, distance)


def test_the_big_code_is_a_white_h() -> None:
    big = max(LAYOUT.fiducials, key=lambda f: f.side_m)
    art = render_face(LAYOUT, "top", 75 / 0.8)  # ten pixels per cell of the big code
    centres = [22, 32, 42, 52]  # its 4x4 data cells, after a 7.5 px margin and its border
    cells = (art[np.ix_(centres, centres)] > 127).astype(int)
    assert big.marker_id == 269
    assert cells.tolist() == [[1, 0, 0, 1], [1, 1, 1, 1], [1, 0, 0, 1], [1, 0, 0, 1]]
    assert big.side_m == pytest.approx(0.8 * 6 / 7.5)


def test_nested_fiducials_sit_in_white_cells_of_their_hosts() -> None:
    big, small, tiny = (LAYOUT.by_id[i] for i in (269, 45, 228))
    cell = big.side_m / 6
    assert small.side_m == pytest.approx(0.75 * cell)
    assert small.centre_m == pytest.approx((0.0, cell / 2, 0.0))
    assert tiny.side_m == pytest.approx(small.side_m / 6)
    assert tiny.centre_m == small.centre_m
    assert _bits(45)[1:3, 1:3].all(), "the small code's 2x2 centre must be white"
    # the small code's quiet zone (one of its cells all round) is white in the big code
    ppm = 8 * 360 / 0.8
    art = render_face(LAYOUT, "top", ppm)
    quiet = small.side_m * 8 / 6
    u = 0.4 * ppm
    v = (0.4 - small.centre_m[1]) * ppm
    half = quiet / 2 * ppm
    ring = art[round(v - half) : round(v + half), round(u - half) : round(u + half)].copy()
    inner = round(small.side_m / 2 * ppm)
    c = ring.shape[0] // 2
    ring[c - inner : c + inner, c - inner : c + inner] = 255
    assert ring.min() == 255


def test_walls_carry_their_codes_on_outer_faces() -> None:
    for name, normal in {
        "north": (0, 1),
        "east": (1, 0),
        "south": (0, -1),
        "west": (-1, 0),
    }.items():
        face = LAYOUT.face(name)
        fid = next(f for f in LAYOUT.fiducials if f.face == name)
        outward = np.array(fid.rotation)[:, 2]
        assert outward[:2] == pytest.approx(normal)
        assert fid.centre_m[2] == pytest.approx(-LAYOUT.wall_height_m / 2)  # below the top
        z = face.corners_m()[:, 2]
        assert (z.max(), z.min()) == pytest.approx((0.0, -LAYOUT.wall_height_m))
        assert fid.side_m < face.height_m


@pytest.mark.parametrize("pad_px", [40, 150, 1000])
def test_every_top_fiducial_decodes_from_the_art(pad_px: int) -> None:
    art = np.ascontiguousarray(render_face(LAYOUT, "top", 2880 / 0.8))
    small = cv2.resize(art, (pad_px, pad_px), interpolation=cv2.INTER_AREA)
    frame = np.asarray(
        cv2.copyMakeBorder(small, 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=90), np.uint8
    )
    found = {
        o.marker_id for o in FiducialSearch(LAYOUT).find(frame, (0, 0, *frame.shape[::-1]), 1.0)
    }
    expected = {269} | ({45} if pad_px >= 150 else set()) | ({228} if pad_px >= 1000 else set())
    assert expected <= found


def test_png_export_is_true_scale_with_its_dpi(tmp_path: Path) -> None:
    out = write_marker(tmp_path / "pad.png", size_m=0.2, dpi=150)
    image = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert image is not None
    assert image.shape == (round(0.2 / 0.0254 * 150),) * 2
    dpi = read_png_dpi(out)
    assert dpi is not None and dpi == pytest.approx((150, 150), abs=0.02)  # px per metre
    assert set(np.unique(image)) <= {0, 255}
    assert b"pad 0.2 m, 150 dpi" in out.read_bytes()


def test_png_dpi_is_what_pillow_reads(tmp_path: Path) -> None:
    from PIL import Image  # Pillow is a dependency of matplotlib, itself a dependency

    out = write_marker(tmp_path / "pad.png", size_m=0.1, dpi=300)
    with Image.open(out) as img:
        assert img.info["dpi"] == pytest.approx((300, 300), abs=0.02)
        assert img.size == (round(0.1 / 0.0254 * 300),) * 2


def test_pdf_export_page_is_the_pad(tmp_path: Path) -> None:
    out = write_marker(tmp_path / "pad.pdf", size_m=0.25, dpi=100)
    data = out.read_bytes()
    assert data.startswith(b"%PDF-1.4") and data.rstrip().endswith(b"%%EOF")
    box = re.search(rb"/MediaBox \[0 0 ([\d.]+) ([\d.]+)\]", data)
    assert box is not None
    side_pt = round(0.25 / 0.0254 * 100) / 100 * 72
    assert float(box.group(1)) == pytest.approx(side_pt, abs=0.01)
    assert float(box.group(2)) == pytest.approx(side_pt, abs=0.01)
    assert b"/Keywords (dpi=100)" in data
    width = int(re.search(rb"/Width (\d+)", data).group(1))  # type: ignore[union-attr]
    assert width == round(0.25 / 0.0254 * 100)
    stream = data.index(b"stream\n") + 7
    pixels = zlib.decompressobj().decompress(data[stream:])
    assert len(pixels) == width * width


def test_wall_art_exports(tmp_path: Path) -> None:
    out = write_marker(tmp_path / "north.png", size_m=0.4, dpi=50, face="north")
    image = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert image is not None
    assert image.shape == (round(0.4 * 0.35 / 0.0254 * 50), round(0.4 / 0.0254 * 50))
    assert image.min() == 0 and image.max() == 255


def test_export_rejects_what_it_cannot_write(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.png or \.pdf"):
        write_marker(tmp_path / "pad.jpg")
    with pytest.raises(ValueError, match="dpi"):
        write_marker(tmp_path / "pad.png", dpi=0)
    with pytest.raises(ValueError, match="size_m"):
        helipad_layout(0.0)
    with pytest.raises(KeyError, match="faces are"):
        LAYOUT.face("roof")
