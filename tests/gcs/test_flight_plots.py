"""The report's figures as figure objects (matplotlib Figure and Axes, not pixels): the top
view's touchdown zoom, the phases and camera switch on the plots against time, the blank
before the pad is first seen, the annotated box step, and the figures of ``helipad
evaluate`` and ``compare-modes``."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon, Rectangle

from gcs.commands.autonomy_compare import why_ended
from gcs.flightlog import FlightLog, phase_spans, read_flight
from gcs.flightlog.analysis import camera_switches, first_sighting
from gcs.plots.autonomy import Track, deviation_graph_figure, trajectories_figure
from gcs.plots.flight import (
    plot_altitude_velocity,
    plot_deviation,
    plot_phases,
    plot_top_view,
    surface_steps,
    write_flight_plots,
)
from tests.gcs.flight_script import BOX_M, TOUCHDOWN, write_flight


@pytest.fixture
def simulated(tmp_path: Path):  # type: ignore[no-untyped-def]
    return read_flight(write_flight(tmp_path, truth=True))


def _axes(fig: Figure, label: str) -> Axes:
    found = [ax for ax in fig.axes if ax.get_label() == label]
    assert len(found) == 1, [ax.get_label() for ax in fig.axes]
    return found[0]


def _texts(ax: Axes) -> str:
    return "\n".join(t.get_text() for t in ax.texts)


def _lines(ax: Axes, label: str) -> list[Line2D]:
    return [line for line in ax.get_lines() if line.get_label() == label]


def test_top_view_zooms_on_the_touchdown(simulated) -> None:  # type: ignore[no-untyped-def]
    fig = plot_top_view(simulated)
    zoom = _axes(fig, "touchdown")
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    north, east = TOUCHDOWN
    end = simulated.decisions[-1]["telemetry"]  # 0.3 m short of the pad centre: shown too
    for n, e in ((0.0, 0.0), (north, east), (end["north_m"], end["east_m"])):
        assert x0 + 0.03 < e < x1 - 0.03 and y0 + 0.03 < n < y1 - 0.03
    # a 0.5 m pad with a few cm of margin: 2 cm is more than 2 % of the zoom's width
    assert 0.5 <= x1 - x0 < 0.8 and abs((x1 - x0) - (y1 - y0)) < 1e-9
    assert "2.0 cm from the pad centre" in zoom.get_title()
    main = fig.axes[0]
    pads = [p for p in main.patches if isinstance(p, Polygon)]
    assert len(pads) == 1 and pads[0].get_label() == "pad (box top), to scale"
    corners = np.asarray(pads[0].get_xy())[:4]  # east, north
    assert np.allclose(sorted(set(corners[:, 0].round(3))), [-0.25, 0.25])
    (end,) = _lines(main, "end (telemetry)")
    (centre,) = _lines(main, "pad centre")
    assert end.get_zorder() > centre.get_zorder() and end.get_markerfacecolor() == "none"
    assert "seed 7" in main.get_title() and "flight test01" in main.get_title()
    info = _texts(_axes(fig, "wind"))
    assert "wind 1.00 m/s toward 270°" in info and "seed 7" in info and "test01" in info
    assert any(
        t.arrow_patch is not None for t in _axes(fig, "wind").texts if hasattr(t, "arrow_patch")
    )


def test_top_view_without_truth_zooms_on_the_end(tmp_path: Path) -> None:
    flight = read_flight(write_flight(tmp_path))
    fig = plot_top_view(flight)
    zoom = _axes(fig, "touchdown")
    north = flight.decisions[-1]["telemetry"]["north_m"]
    assert zoom.get_ylim()[0] < north < zoom.get_ylim()[1]
    assert zoom.get_title().startswith("end (telemetry): ")  # not called a touchdown
    assert "wind not in the log" in _texts(_axes(fig, "wind"))


def _phase_bands(ax: Axes) -> list[tuple[str, float, float]]:
    bands = []
    for patch in ax.patches:
        label = str(patch.get_label())
        if isinstance(patch, Rectangle) and label.startswith("phase "):
            bands.append(
                (label.removeprefix("phase "), patch.get_x(), patch.get_x() + patch.get_width())
            )
    return bands


def test_deviation_shades_phases_marks_the_switch_and_leaves_search_blank(
    simulated,  # type: ignore[no-untyped-def]
) -> None:
    fig = plot_deviation(simulated)
    by_time, by_entry = fig.axes[0], fig.axes[1]
    spans = phase_spans(simulated.decisions)
    for (name, start, end), span in zip(_phase_bands(by_time), spans, strict=True):
        assert name == span.phase and start == pytest.approx(span.start_s)
        assert end == pytest.approx(span.end_s)
    # per transition: approach's six entries, the loss, align's five (descend adds none)
    assert _phase_bands(by_entry) == [
        ("approach", 0.5, 6.5),
        ("lost", 6.5, 7.5),
        ("align", 7.5, 12.5),
    ]
    (switch,) = camera_switches(simulated.decisions)
    assert (switch.from_camera, switch.to_camera) == ("forward", "down")
    (line,) = _lines(by_time, "camera forward → down")
    assert line.get_xdata()[0] == pytest.approx(switch.t_s)
    assert _lines(by_entry, "camera forward → down")
    # take-off and search come before the first sighting: no zone is drawn there
    first_t = simulated.decisions[first_sighting(simulated.decisions) or 0]["t_s"]
    lost = [c for c in by_time.collections if c.get_label() == "lost"]
    assert len(lost) == 1 and len(lost[0].get_offsets()) == 3  # the three ticks of "lost"
    assert all(t >= first_t for t, _ in np.asarray(lost[0].get_offsets()))
    assert "pad not seen yet" in _texts(by_time)
    legend = [t.get_text() for t in by_time.get_legend().get_texts()]
    assert {"goal", "lost", "camera forward → down", "phase search"} <= set(legend)


def test_altitude_says_what_it_measures_and_explains_the_box_step(
    simulated,  # type: ignore[no-untyped-def]
) -> None:
    fig = plot_altitude_velocity(simulated)
    top = fig.axes[0]
    legend = [t.get_text() for t in top.get_legend().get_texts()]
    assert any(x.startswith("above the surface below") for x in legend)
    assert "above the take-off point" in legend and f"box top ({BOX_M:.2f} m)" in legend
    assert top.get_ylabel() == "height, m"
    notes = [t for t in top.texts if "onto the box" in t.get_text()]
    assert len(notes) == 1 and f"{BOX_M:.2f} m lower" in notes[0].get_text()
    assert [b[0] for b in _phase_bands(top)] == [s.phase for s in phase_spans(simulated.decisions)]
    assert _lines(top, "camera forward → down") and _lines(fig.axes[1], "camera forward → down")


@pytest.mark.parametrize(
    ("ranged", "config", "label"),
    [
        (True, "[autonomy]\nrangefinder_sees_pad = false\n", "above the floor"),
        (False, "[autonomy]\nrangefinder_sees_pad = false\n", "the autopilot's altitude"),
        (False, "[link]\n", "the autopilot's altitude"),
    ],
)
def test_a_firmware_flights_height_is_not_said_to_be_over_the_box(
    simulated,
    ranged: bool,
    config: str,
    label: str,  # type: ignore[no-untyped-def]
) -> None:
    """A firmware SITL's physics has no box: its altitude never steps onto it, and the
    legend says what the altitude is above; the box top is drawn as the cameras' only."""
    decisions = [
        {**d, "telemetry": {**d["telemetry"], "ranged": ranged}} for d in simulated.decisions
    ]
    flight = replace(simulated, decisions=decisions, config_text=config)
    top = plot_altitude_velocity(flight).axes[0]
    legend = [t.get_text() for t in top.get_legend().get_texts()]
    assert any(x.startswith(label) for x in legend), legend
    drawn = ",\nthe cameras' world only" if "sees_pad = false" in config else ""
    assert f"box top ({BOX_M:.2f} m{drawn})" in legend
    assert not [t for t in top.texts if "box" in t.get_text()]  # no surface step explained


def test_surface_steps_are_not_climbs() -> None:
    t = np.arange(6) * 0.1
    rangefinder = np.array([1.2, 1.2, 0.9, 0.9, 0.6, 0.6])
    home = np.array([1.2, 1.2, 1.2, 1.2, 0.9, 0.9])  # the second drop is the vehicle's
    assert surface_steps(t, rangefinder, home) == [(pytest.approx(0.2), pytest.approx(-0.3))]
    assert len(surface_steps(t, rangefinder, None)) == 2


def test_a_flight_without_decisions_still_draws(tmp_path: Path) -> None:
    with FlightLog(tmp_path, config_toml="", flight_id="empty1") as log:
        log.write_event("link", 0.0, "connected")
    flight = read_flight(log.path)
    for draw in (plot_deviation, plot_top_view, plot_altitude_velocity, plot_phases):
        fig = draw(flight)
        assert any("no " in t.get_text() for ax in fig.axes for t in ax.texts), draw.__name__
    out = tmp_path / "out"
    out.mkdir()
    assert len(write_flight_plots(flight, out)) == 4


def test_a_flight_that_never_sees_the_pad(tmp_path: Path) -> None:
    flight = read_flight(write_flight(tmp_path))
    blind = [dict(r, cell=None, deviation=3) for r in flight.decisions]
    fig = plot_deviation(replace(flight, decisions=blind))
    assert "the pad was never seen" in _texts(fig.axes[0])
    assert not [c for c in fig.axes[0].collections if len(c.get_offsets())]


def test_trajectories_name_every_flight_and_marker() -> None:
    tracks = [
        Track("seed 0: landed_on_pad, 4.0 cm", [3.0, 1.0, 0.04], [0.0, 0.2, 0.0], (0.04, 0.0), "0"),
        Track("seed 1: timeout", [-4.0, -2.0], [1.0, 0.5], None, "1"),
    ]
    fig = trajectories_figure(tracks, (0.25, 0.25), "2 flights")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:5] == [
        "pad (box top)",
        "pad centre",
        "start",
        "touchdown",
        "last point (no touchdown)",
    ]
    assert legend[5:] == [t.label for t in tracks]
    near = fig.axes[1]
    assert [t.get_text() for t in near.texts] == ["0"]  # the touchdown tagged, not the timeout
    assert near.get_xlim()[0] <= -0.25 and near.get_xlim()[1] >= 0.25


def test_the_trajectories_legend_fits_in_the_picture() -> None:
    """Twenty flights with the longest labels evaluate writes: no label cut at an edge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    tracks = [
        Track(f"seed {i}: landed on pad, {i + 0.5:.1f} cm", [3.0, 0.0], [1.0, 0.0], (0.0, 0.0))
        for i in range(10, 30)
    ]
    fig = trajectories_figure(tracks, (0.25, 0.25), "20 flights (seeds 10-29)")
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    box = fig.legends[0].get_window_extent(canvas.get_renderer())
    assert box.x0 >= 0.0 and box.y0 >= 0.0
    assert box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1


def test_a_touchdown_far_off_does_not_shrink_the_view_over_the_pad() -> None:
    tracks = [
        Track("seed 0: landed on pad, 4.0 cm", [3.0, 0.04], [0.0, 0.0], (0.04, 0.0), "0"),
        Track("seed 1: landed off pad, 25.3 m", [3.0, -14.0], [0.0, 21.0], (-14.0, 21.0), "1"),
    ]
    near = trajectories_figure(tracks, (0.25, 0.25), "2 flights").axes[1]
    assert near.get_xlim()[1] < 1.0 and near.get_ylim()[1] < 1.0
    whole = trajectories_figure(tracks, (0.25, 0.25), "2 flights").axes[0]
    assert whole.get_xlim()[1] >= 21.0


def test_distances_are_written_in_centimetres_under_a_metre_else_in_metres() -> None:
    from gcs.plots import distance_text

    assert distance_text(0.0412) == "4.1 cm"
    assert distance_text(0.999) == "99.9 cm"
    assert distance_text(25.3099) == "25.3 m"


def test_deviation_graph_rows_and_early_ends() -> None:
    lines = {"teleoperation": [2, 3, 2, 1], "assistive": [2, 1, 0, 1, 0, 1, 0, 1, 0]}
    ends = {"teleoperation": "flight time up (120 s) before 8 transitions"}
    fig = deviation_graph_figure(lines, "seed 0", max_transitions=8, ends=ends)
    assert len(fig.axes) == 2  # one row per series: no line hides another
    short, full = fig.axes
    assert short.get_title(loc="left") == "teleoperation: 3 transitions"
    assert "ended after 3 transitions:\nflight time up (120 s) before 8 transitions" in _texts(
        short
    )
    assert not full.texts
    assert short.get_xlim() == full.get_xlim() == (-0.5, 8.5)


def test_why_a_hover_flight_ended() -> None:
    def record(outcome: str) -> Any:
        return SimpleNamespace(outcome=outcome, duration_s=60.2)

    assert why_ended(record("timeout"), 50) == "flight time up (60 s) before 50 transitions"
    assert why_ended(record("geofence"), 50) == "left the geofence after 60 s"
    assert why_ended(record("transitions"), 50) == "reached the 50 transitions"
