"""Tests for control.safety: the potential field, bending, vetoes, assist, never raising."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.geometry import image_from_body
from control.safety import (
    BORDERS,
    FieldConfig,
    Move,
    field_force,
    field_velocity,
    near_borders,
    shape,
)
from control.signals import CameraName, Mode

CFG = FieldConfig()
DOWN_GOAL = (0.0, 0.0)
FWD_GOAL = (0.0, 0.8)
any_float = st.floats(allow_nan=True, allow_infinity=True)
speed = st.floats(-3.0, 3.0)


def outward_image_speed(camera: CameraName, move: Move, border: str) -> float:
    """How fast the move carries the marker towards ``border`` (image units, > 0 = out)."""
    du, dv = image_from_body(camera, move.forward_m_s, move.right_m_s)
    nu, nv = BORDERS[border]
    return du * nu + dv * nv


def test_attraction_points_to_the_goal_and_repulsion_inwards() -> None:
    f = field_force(CFG, 0.5, -0.3, DOWN_GOAL)
    assert (f.att_u, f.att_v) == pytest.approx((-0.5, 0.3))
    assert (f.rep_u, f.rep_v) == (0.0, 0.0)
    f = field_force(CFG, 0.9, 0.0, DOWN_GOAL)
    assert f.rep_u == pytest.approx(-0.05 * (1 / 0.1 - 1 / 0.2) / 0.01)
    assert [b for b, _ in f.borders] == ["right"] and f.borders[0][1] == pytest.approx(0.1)


def test_repulsion_is_capped_at_the_border() -> None:
    f = field_force(CFG, 1.0, 1.0, DOWN_GOAL)
    assert math.isfinite(f.rep_u) and math.isfinite(f.rep_v)
    fv, rv = field_velocity(CFG, CameraName.DOWN, 1.0, 1.0, DOWN_GOAL)
    assert math.hypot(fv, rv) <= CFG.max_field_m_s + 1e-12


def test_down_camera_field_flies_towards_the_marker() -> None:
    # marker up-right in the downward image: pad ahead-right, fly forward-right
    f, r = field_velocity(CFG, CameraName.DOWN, 0.4, -0.4, DOWN_GOAL)
    assert f > 0 and r > 0


def test_forward_camera_field_advances_to_a_far_marker() -> None:
    f, _ = field_velocity(CFG, CameraName.FORWARD, 0.0, 0.2, FWD_GOAL)
    assert f > 0  # marker above the lower-middle goal: fly on
    f, _ = field_velocity(CFG, CameraName.FORWARD, 0.0, 0.95, FWD_GOAL)
    assert f < 0  # marker at the bottom edge: back off


def test_autonomous_bends_a_move_towards_a_near_border() -> None:
    # marker at the right edge of the downward image; the move flies forward-left
    v = shape(CFG, CameraName.DOWN, Mode.AUTONOMOUS, Move(0.5, -0.5), (0.88, 0.0), DOWN_GOAL)
    assert v.bent and not v.vetoed and v.repelled == ("right",)
    assert v.move.right_m_s >= 0.0  # the leftward component is gone, repulsion added
    assert v.move.forward_m_s == pytest.approx(0.5)
    assert any("bent" in r for r in v.reasons) and any("right border" in r for r in v.reasons)


def test_autonomous_vetoes_a_move_straight_out() -> None:
    v = shape(CFG, CameraName.DOWN, Mode.AUTONOMOUS, Move(0.0, -0.8), (0.9, 0.0), DOWN_GOAL)
    assert v.vetoed
    assert v.move.right_m_s > 0.0  # the field flies towards the marker instead
    assert any("vetoed" in r for r in v.reasons)


def test_autonomous_leaves_inner_moves_alone() -> None:
    v = shape(CFG, CameraName.DOWN, Mode.AUTONOMOUS, Move(0.3, 0.2, 0.1), (0.1, 0.1), DOWN_GOAL)
    assert v.move == Move(0.3, 0.2, 0.1) and not v.bent and not v.repelled


def test_assistive_adds_the_field_and_damps_the_pilot() -> None:
    pilot = Move(0.0, -1.0)  # pushing the marker out through the right border
    far = shape(CFG, CameraName.DOWN, Mode.ASSISTIVE, pilot, (0.85, 0.0), DOWN_GOAL)
    near = shape(CFG, CameraName.DOWN, Mode.ASSISTIVE, pilot, (0.95, 0.0), DOWN_GOAL)
    assert far.bent and near.bent
    assert near.move.right_m_s >= 0.0  # within d_hard nothing outward survives
    assert far.move.right_m_s > pilot.right_m_s
    inner = shape(CFG, CameraName.DOWN, Mode.ASSISTIVE, Move(), (0.5, 0.0), DOWN_GOAL)
    assert inner.move.right_m_s > 0  # attraction towards the goal
    assert any("assist" in r for r in inner.reasons)


def test_manual_changes_nothing() -> None:
    m = Move(1.0, -1.0, 0.5)
    assert shape(CFG, CameraName.DOWN, Mode.MANUAL, m, (0.99, 0.99), DOWN_GOAL).move == m


def test_forward_camera_yaw_that_turns_the_marker_out_is_cut() -> None:
    # marker near the left edge; a clockwise yaw moves it further left
    v = shape(CFG, CameraName.FORWARD, Mode.AUTONOMOUS, Move(0, 0, 0.5), (-0.9, 0.5), FWD_GOAL)
    assert v.move.yaw_rate_rad_s == 0.0
    v = shape(CFG, CameraName.FORWARD, Mode.AUTONOMOUS, Move(0, 0, -0.5), (-0.9, 0.5), FWD_GOAL)
    assert v.move.yaw_rate_rad_s == -0.5


@given(any_float, any_float, any_float, st.one_of(st.none(), st.tuples(any_float, any_float)),
       st.sampled_from(list(Mode)), st.sampled_from(list(CameraName)), any_float)  # fmt: skip
def test_shape_never_raises_and_is_finite(
    f: float, r: float, y: float, marker: tuple[float, float] | None, mode: Mode,
    camera: CameraName, scale: float,
) -> None:  # fmt: skip
    v = shape(CFG, camera, mode, Move(f, r, y), marker, DOWN_GOAL, scale)
    values = (v.move.forward_m_s, v.move.right_m_s, v.move.yaw_rate_rad_s)
    if all(math.isfinite(x) for x in (f, r, y, scale)) and (
        marker is None or mode == Mode.MANUAL or all(math.isfinite(c) for c in marker)
    ):
        assert v.safe
    else:
        assert not v.safe and v.move == Move() and v.reasons
    assert all(math.isfinite(x) for x in values)


SHAPED_MODES = [Mode.AUTONOMOUS, Mode.ASSISTIVE]


@given(speed, speed, speed, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
       st.sampled_from(list(CameraName)), st.sampled_from(SHAPED_MODES))  # fmt: skip
def test_no_move_pushes_a_marker_near_a_border_further_out(
    f: float, r: float, y: float, u: float, v: float, camera: CameraName, mode: Mode
) -> None:
    goal = DOWN_GOAL if camera == CameraName.DOWN else FWD_GOAL
    verdict = shape(CFG, camera, mode, Move(f, r, y), (u, v), goal)
    limit = CFG.d0 if mode == Mode.AUTONOMOUS else CFG.d_hard
    for border, _ in near_borders(u, v, limit):
        assert outward_image_speed(camera, verdict.move, border) <= 1e-9
        if camera == CameraName.FORWARD and border in ("left", "right"):
            du_yaw = -verdict.move.yaw_rate_rad_s  # clockwise yaw moves the marker left
            assert du_yaw * BORDERS[border][0] <= 1e-12
        if camera == CameraName.DOWN:
            assert verdict.move.yaw_rate_rad_s == 0.0


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="d_min <= d_hard < d0"):
        FieldConfig(d_hard=0.3)
    with pytest.raises(ValueError, match="k_rep"):
        FieldConfig(k_rep=-1.0)


def test_hover_field_acts_on_the_level_position_and_constrains_both() -> None:
    from control.safety import HOVER_FIELD

    # the picture swung the marker to the top border; level it is 0.4 from it
    raw, level = (0.0, -0.95), (0.0, -0.6)
    back = Move(-0.3, 0.0, 0.0)  # flying back moves the marker up: out through the top
    v = shape(HOVER_FIELD, CameraName.DOWN, Mode.AUTONOMOUS, back, raw, DOWN_GOAL, 1.0, level)
    assert outward_image_speed(CameraName.DOWN, v.move, "top") <= 1e-9
    assert "top" in v.repelled
    # the force is the level position's: weak there, the cap at the raw position
    swung = shape(HOVER_FIELD, CameraName.DOWN, Mode.AUTONOMOUS, Move(), raw, DOWN_GOAL)
    calm = shape(HOVER_FIELD, CameraName.DOWN, Mode.AUTONOMOUS, Move(), raw, DOWN_GOAL, 1.0, level)
    assert swung.move.forward_m_s == pytest.approx(HOVER_FIELD.max_field_m_s)
    assert 0.0 < calm.move.forward_m_s < 0.15


def test_floor_repulsion_does_not_stack_on_an_inward_move() -> None:
    cfg = FieldConfig(d0=0.5, repulsion="floor")
    add = FieldConfig(d0=0.5)
    marker = (0.0, -0.8)  # near the top: the field flies forward (towards the pad)
    rep = field_velocity(cfg, CameraName.DOWN, *marker, DOWN_GOAL, attractive=False)[0]
    assert rep > 0.2
    fast = Move(rep + 0.3, 0.1, 0.0)
    floored = shape(cfg, CameraName.DOWN, Mode.AUTONOMOUS, fast, marker, DOWN_GOAL).move
    assert floored.forward_m_s == pytest.approx(fast.forward_m_s)  # already faster inward
    stacked = shape(add, CameraName.DOWN, Mode.AUTONOMOUS, fast, marker, DOWN_GOAL).move
    assert stacked.forward_m_s == pytest.approx(fast.forward_m_s + rep)
    slow = shape(cfg, CameraName.DOWN, Mode.AUTONOMOUS, Move(0.05, 0.1), marker, DOWN_GOAL).move
    assert slow.forward_m_s == pytest.approx(rep) and slow.right_m_s == pytest.approx(0.1)


def test_lookahead_brakes_a_marker_heading_for_a_border() -> None:
    cfg = FieldConfig(d0=0.5, repulsion="floor", lookahead_s=0.7)
    marker = (0.4, 0.0)  # inside d0 of no border
    heading_out = (1.0, 0.0)  # moving right in the image at 1 unit/s
    still = shape(cfg, CameraName.DOWN, Mode.AUTONOMOUS, Move(), marker, DOWN_GOAL)
    moving = shape(
        cfg, CameraName.DOWN, Mode.AUTONOMOUS, Move(), marker, DOWN_GOAL, 1.0, None, heading_out
    )
    assert still.move == Move() and not still.repelled
    assert moving.repelled == ("right",)
    assert outward_image_speed(CameraName.DOWN, moving.move, "right") < 0.0  # braking
    with pytest.raises(ValueError, match="lookahead_s"):
        FieldConfig(lookahead_s=-1.0)
    with pytest.raises(ValueError, match="repulsion"):
        FieldConfig(repulsion="sum")  # type: ignore[arg-type]


pairs = st.one_of(st.none(), st.tuples(any_float, any_float))


@given(speed, speed, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), pairs, pairs,
       st.sampled_from(SHAPED_MODES), st.sampled_from(list(CameraName)))  # fmt: skip
def test_hover_field_never_pushes_a_marker_near_a_border_further_out(
    f: float, r: float, u: float, v: float, level: tuple[float, float] | None,
    rate: tuple[float, float] | None, mode: Mode, camera: CameraName,
) -> None:  # fmt: skip
    from control.safety import HOVER_FIELD

    goal = DOWN_GOAL if camera == CameraName.DOWN else FWD_GOAL
    verdict = shape(HOVER_FIELD, camera, mode, Move(f, r, 0.0), (u, v), goal, 1.0, level, rate)
    assert verdict.safe
    values = (verdict.move.forward_m_s, verdict.move.right_m_s, verdict.move.yaw_rate_rad_s)
    assert all(math.isfinite(x) for x in values)
    limit = HOVER_FIELD.d0 if mode == Mode.AUTONOMOUS else HOVER_FIELD.d_hard
    for border, _ in near_borders(u, v, limit):
        assert outward_image_speed(camera, verdict.move, border) <= 1e-9
