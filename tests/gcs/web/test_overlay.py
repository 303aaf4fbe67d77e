"""The console's camera overlay on rendered frames: the policy's zones shaded where
``control.grid`` puts them for each camera and grid, the pad drawn over them untinted, a
legend, and nothing shaded on a camera the vision did not look at."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from control.grid import GridConfig, Zone, cell_of, zone_of
from control.signals import CameraName
from gcs.web.overlay import ZONE_COLOURS, OverlayInfo, render_jpeg, zone_layer

pytestmark = pytest.mark.quick

H, W = 480, 640
GREY = 128


def _render(info: OverlayInfo, image: np.ndarray | None = None) -> np.ndarray:
    frame = np.full((H, W, 3), GREY, np.uint8) if image is None else image
    jpeg = render_jpeg(frame, None, info, quality=95)
    out = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert out is not None and out.shape == (H, W, 3)
    return np.asarray(out)


def _info(camera: CameraName, grid: GridConfig, *, looked: bool = True) -> OverlayInfo:
    return OverlayInfo(str(camera), True, looked, grid, None, "search")


def _pixel(out: np.ndarray, grid: GridConfig, row: int, col: int) -> np.ndarray:
    """The BGR colour at the centre of a cell (0-based row, col), averaged over 5x5; in the
    bottom row, higher up (its lower part is under the label bar)."""
    up = 0.3 if row == grid.n - 1 else 0.5
    y, x = round((row + up) * H / grid.n), round((col + 0.5) * W / grid.n)
    return out[y - 2 : y + 3, x - 2 : x + 3].reshape(-1, 3).mean(axis=0)


def _zone_seen(px: np.ndarray) -> Zone | None:
    """Which zone's tint a grey pixel took on (None: untinted)."""
    b, g, r = (float(c) - GREY for c in px)
    if max(abs(b), abs(g), abs(r)) < 6:
        return None
    if g > 8 and g > b + 8 and g > r + 8:
        return Zone.GOAL
    if b > 8 and b > g + 8 and b > r + 8:
        return Zone.SAFE
    if b > 8 and r > 8 and g < min(b, r) - 8:
        return Zone.DANGER
    raise AssertionError(f"a tint of no zone: {px}")


@pytest.mark.parametrize("n", [5, 10])
@pytest.mark.parametrize("camera", list(CameraName))
def test_every_cell_is_shaded_as_the_autonomy_zones_it(camera: CameraName, n: int) -> None:
    grid = replace(GridConfig(), n=n)
    out = _render(_info(camera, grid))
    for row in range(n):
        for col in range(n):
            if row == n - 1 and col >= n // 2:
                continue  # the legend sits there, above the label bar
            cell = n * row + col + 1
            assert _zone_seen(_pixel(out, grid, row, col)) == zone_of(grid, camera, cell), (
                camera, n, cell,
            )  # fmt: skip


def test_the_goal_cells_are_the_cameras_own() -> None:
    grid = GridConfig()  # 5x5: cell 13 for the downward camera, 23 for the forward one
    down, forward = _render(_info(CameraName.DOWN, grid)), _render(_info(CameraName.FORWARD, grid))
    assert _zone_seen(_pixel(down, grid, 2, 2)) is Zone.GOAL
    assert _zone_seen(_pixel(forward, grid, 2, 2)) is Zone.SAFE
    assert _zone_seen(_pixel(forward, grid, 4, 2)) is Zone.GOAL
    assert _zone_seen(_pixel(down, grid, 4, 2)) is Zone.DANGER
    # and they are where the autonomy puts a pad seen at the goal point
    assert cell_of(grid, *grid.goal_uv(CameraName.FORWARD)) == 23
    assert zone_of(grid, CameraName.FORWARD, 23) is Zone.GOAL


def test_a_camera_the_vision_did_not_look_at_is_not_shaded() -> None:
    grid = GridConfig()
    out = _render(_info(CameraName.FORWARD, grid, looked=False))
    for row, col in [(0, 0), (2, 2), (4, 2), (1, 3)]:
        assert _zone_seen(_pixel(out, grid, row, col)) is None


def test_the_legend_shows_each_zone_and_the_frame_is_not_modified() -> None:
    grid = GridConfig()
    frame = np.full((H, W, 3), GREY, np.uint8)
    before = frame.copy()
    out = _render(_info(CameraName.DOWN, grid), frame)
    assert np.array_equal(frame, before)
    # the swatches: bottom right, above the label bar, each zone's full colour
    corner = out[H - H // 5 : H, W // 2 :].reshape(-1, 3).astype(int)
    for zone, colour in ZONE_COLOURS.items():
        near = np.abs(corner - np.array(colour)).max(axis=1) < 25
        assert near.sum() >= 30, (zone, near.sum())
    # a grey (single channel) frame is shaded too
    grey = _render(_info(CameraName.DOWN, grid), np.full((H, W), GREY, np.uint8))
    assert _zone_seen(_pixel(grey, grid, 2, 2)) is Zone.GOAL


def test_the_zone_layer_is_cached_and_read_only() -> None:
    grid = GridConfig()
    layer = zone_layer(grid, CameraName.DOWN, H, W)
    assert layer is zone_layer(grid, CameraName.DOWN, H, W)
    assert not layer.flags.writeable
    assert tuple(layer[H // 2, W // 2]) == ZONE_COLOURS[Zone.GOAL]
