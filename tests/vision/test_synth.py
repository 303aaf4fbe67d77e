"""The evaluation-frame renderer: its geometry conventions and ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from vision.camera import SITL_DOWNWARD, SITL_FORWARD
from vision.marker import helipad_layout
from vision.synth import (
    Appearance,
    CameraPose,
    downward_pose,
    project_points,
    render_decoys,
    render_pad,
)

LAYOUT = helipad_layout(0.8)


def test_straight_down_puts_the_pad_centre_on_the_principal_point() -> None:
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, downward_pose(2.0), Appearance())
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert truth.centre_px == pytest.approx((SITL_DOWNWARD.cx_px, SITL_DOWNWARD.cy_px))
    tl, tr, br, bl = truth.corners_px  # the art's top-left corner shows top-left at yaw 0
    assert tl[0] < tr[0] and tl[1] < bl[1] and br[0] > bl[0]
    side = 0.8 * SITL_DOWNWARD.fx_px / 2.0
    assert truth.pad_px_across == pytest.approx(side, rel=1e-6)
    # the pad is white at its corners' insides and the big code black just inside its margin
    grey = frame.mean(axis=2)
    inner = truth.corners_px + 0.03 * (np.array(truth.centre_px) - truth.corners_px)
    assert all(grey[round(y), round(x)] > 200 for x, y in inner)


def test_yaw_turns_the_image_and_tilt_moves_the_pad() -> None:
    _, level = render_pad(LAYOUT, SITL_DOWNWARD, downward_pose(2.0, yaw_deg=90.0), Appearance())
    tl = level.corners_px[0]
    assert tl[0] > SITL_DOWNWARD.cx_px and tl[1] < SITL_DOWNWARD.cy_px  # a quarter clockwise
    _, tilted = render_pad(
        LAYOUT, SITL_DOWNWARD, downward_pose(2.0, tilt_deg=10.0, tilt_towards_deg=0.0), Appearance()
    )
    assert tilted.centre_px is not None
    assert tilted.centre_px[0] < SITL_DOWNWARD.cx_px - 20  # looking towards +x: pad moves left


def test_look_at_keeps_the_world_upright() -> None:
    pose = CameraPose.look_at((0.0, -3.0, 2.0))
    north, south = project_points(SITL_FORWARD, pose, np.array([[0, 0.4, 0], [0, -0.4, 0]]))
    assert north[1] < south[1]  # the far edge is higher in the image
    assert north[0] == pytest.approx(SITL_FORWARD.cx_px) and south[0] == pytest.approx(319.5)


def test_walls_hide_the_pad_from_below_the_box_top() -> None:
    # the walls hang below the pad, down to the floor (z from -wall height to 0)
    below = CameraPose.look_at((0.2, -3.0, -0.1), (0.0, 0.0, -0.14))
    _, flat = render_pad(LAYOUT, SITL_FORWARD, below, Appearance())
    _, boxed = render_pad(LAYOUT, SITL_FORWARD, below, Appearance(box_walls=True))
    assert flat.visible_ids == ()  # the flat pad is seen from underneath
    assert boxed.visible_ids == (327,)  # only the near (south) wall's outer face
    above = CameraPose.look_at((0.2, -3.0, 0.8), (0.0, 0.0, 0.0))
    image, seen = render_pad(LAYOUT, SITL_FORWARD, above, Appearance(box_walls=True))
    assert {269, 327} <= set(seen.visible_ids)  # from above the top: the pad and the near wall
    assert not {199, 528, 571} & set(seen.visible_ids)  # the other walls face away
    south = project_points(SITL_FORWARD, above, LAYOUT.face("south").corners_m())
    top = project_points(SITL_FORWARD, above, LAYOUT.pad_corners_m())
    assert south[:2] == pytest.approx(top[[3, 2]])  # the wall's top edge is the pad's near edge
    assert south[2:, 1].min() > top[:, 1].max() + 10  # and it hangs below, in the image too
    grey = image.mean(axis=2)
    x, y = (south[2] + south[3]) / 2 + [0.0, -1.5]  # just above the wall's bottom edge
    assert grey[round(y), round(x)] > 150  # the wall's white margin, not the ground


def test_randomness_is_an_argument() -> None:
    with pytest.raises(ValueError, match="rng"):
        render_pad(LAYOUT, SITL_DOWNWARD, downward_pose(2.0), Appearance(noise_std=2.0))
    with pytest.raises(ValueError, match="rng"):
        render_pad(LAYOUT, SITL_DOWNWARD, downward_pose(2.0), Appearance(texture=10.0))
    a = render_decoys(SITL_FORWARD, np.random.default_rng(5))
    b = render_decoys(SITL_FORWARD, np.random.default_rng(5))
    assert np.array_equal(a, b) and a.shape == (360, 640, 3)


def test_lighting_blur_noise_and_glare_change_the_frame() -> None:
    pose = downward_pose(2.0)
    plain, _ = render_pad(LAYOUT, SITL_DOWNWARD, pose, Appearance())
    rng = np.random.default_rng(8)
    dark, _ = render_pad(LAYOUT, SITL_DOWNWARD, pose, Appearance(gain=0.4), rng)
    assert dark.mean() < 0.5 * plain.mean()
    busy, _ = render_pad(
        LAYOUT, SITL_DOWNWARD, pose, Appearance(noise_std=5, blur_sigma_px=1, glare=120), rng
    )
    assert busy.max() == 255 and not np.array_equal(busy, plain)
