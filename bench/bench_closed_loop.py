"""Closed-loop simulation speed: simulated seconds per CPU second, one process.

Run: ``.venv/bin/python bench/bench_closed_loop.py [--seeds N]``

Flies default-scenario landings (take-off to touchdown, the real ``Autonomy`` with the
shipped policy, one camera at 30 Hz, 200 Hz physics, the default frame and link latency)
three ways in the same run:

1. **physics only**: the vehicle model and the autopilot shell under the same flights'
   recorded setpoints (no perception, no autonomy) — the baseline;
2. **truth perception**: the pad's true image position instead of render + detect (the
   training rig);
3. **rendered**: the renderer and the one perception path the daemon flies with, the
   detector on every frame (what ``helipad evaluate`` flies).

Inside the rendered row, the CPU time of OpenCV's ArUco decoding alone (every
``detectMarkersWithConfidence`` call, timed by a wrapper the bench puts round the
detector's decoders) and the rate that would be left if everything else were free: the
ceiling the detector sets. Then where the rendered flights' CPU goes (``--split``, on by
default): thin timing wrappers round the renderer, the three kinds of detector call (the
tracked region of a rendered window, a whole frame's tracker and cheap passes, a deep
search), the ground truth and ``Autonomy.step``, each with the ArUco decoding inside it;
the rest is the physics, the autopilot shell and the flight's bookkeeping.

The per-process setup (the world's floor texture, the detector's art checks: about 1 s,
paid once by each of ``helipad evaluate``'s workers) is done before the clock starts and
reported on its own (so are the noise banks, shared by a process's flights); each
flight's own setup (its cameras, detectors, autonomy) is timed. CPU time
(``time.process_time``) is used so other load on the shared machine matters less; the
ratios between the rows are the robust numbers. OpenCV runs single-threaded, as in
``helipad evaluate`` (one process per flight). Goal: rendered >= 20x.
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time
from typing import Any, ClassVar

import numpy as np

from control.autonomy import Autonomy, AutonomyConfig
from control.drone_policy import DronePolicy
from control.policies import default_policy_path
from sim.closedloop import perception as rig
from sim.closedloop.episode import EpisodeOptions, EpisodeResult, episode_rngs, run_episode
from sim.closedloop.flights import StartedAutonomy, single_threaded_opencv
from sim.closedloop.perception import RenderedCameras
from sim.closedloop.scenario import DEFAULT_SCENARIO, ScenarioConfig, draw_flight
from sim.closedloop.shell import AutopilotShell
from sim.vehicle import VehicleModel, VelocityBody
from vision.detect import PadDetector
from vision.fiducials import FiducialSearch

GOAL = 20.0


class _Split:
    """CPU seconds per part of a rendered flight, and the ArUco decoding inside each."""

    part = "rest"
    spent: ClassVar[dict[str, float]] = {}
    aruco: ClassVar[dict[str, float]] = {}
    calls: ClassVar[dict[str, int]] = {}

    @classmethod
    def reset(cls) -> None:
        cls.spent, cls.aruco, cls.calls = {}, {}, {}


class _Timed:
    """An ArUco detector whose ``detectMarkersWithConfidence`` adds its CPU time up."""

    spent_s = 0.0

    def __init__(self, detector: Any) -> None:
        self._detector = detector

    def detectMarkersWithConfidence(self, image: Any) -> Any:
        c0 = time.process_time()
        try:
            return self._detector.detectMarkersWithConfidence(image)
        finally:
            dt = time.process_time() - c0
            _Timed.spent_s += dt
            _Split.aruco[_Split.part] = _Split.aruco.get(_Split.part, 0.0) + dt


def _timing(fn: Any, part: str | Any) -> Any:
    """``fn``, adding its CPU time to ``part`` (or ``part(kwargs)``); calls inside another
    part stay there."""

    def timed(*args: Any, **kwargs: Any) -> Any:
        outer = _Split.part
        if outer != "rest":
            return fn(*args, **kwargs)
        name = part if isinstance(part, str) else part(kwargs)
        _Split.part = name
        _Split.calls[name] = _Split.calls.get(name, 0) + 1
        c0 = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            _Split.spent[name] = _Split.spent.get(name, 0.0) + time.process_time() - c0
            _Split.part = outer

    return timed


SPLIT = (
    ("render whole", "whole frames drawn"),
    ("render window", "only the tracked window drawn"),
    ("tracked window", "detector: the tracked region of a window-rendered frame"),
    ("whole frame", "detector: a whole frame's tracker and cheap passes"),
    ("deep search", "detector: the slow passes of a lost track (inline)"),
    ("ground truth", "the renderer's truth for the scores"),
    ("autonomy", "Autonomy.step"),
)


def _time_parts() -> None:
    """Time the parts of every rendered flight from now on (see ``SPLIT``)."""
    names = vars(rig)  # what the rendered flights' cameras call
    names["render"] = _timing(
        names["render"],
        lambda kw: "render whole" if kw.get("window") is None else "render window",
    )
    names["ground_truth"] = _timing(names["ground_truth"], "ground truth")
    for name, part in (
        ("update_within", "tracked window"),
        ("update_quick", "whole frame"),
        ("search_deep", "deep search"),
    ):
        setattr(PadDetector, name, _timing(getattr(PadDetector, name), part))
    StartedAutonomy.step = _timing(StartedAutonomy.step, "autonomy")  # type: ignore[method-assign]


def _time_aruco() -> None:
    """Wrap the decoders of every FiducialSearch made from now on."""
    plain = FiducialSearch.__init__

    def init(self: FiducialSearch, *args: Any, **kwargs: Any) -> None:
        plain(self, *args, **kwargs)
        for name in ("_any_size", "_known_size", "_blurred"):
            setattr(self, name, _Timed(getattr(self, name)))

    FiducialSearch.__init__ = init  # type: ignore[method-assign]


def _fly(seed: int, scenario: ScenarioConfig, perception: str) -> tuple[EpisodeResult, float]:
    policy, _ = DronePolicy.load(default_policy_path())

    def factory(rng: np.random.Generator) -> StartedAutonomy:
        return StartedAutonomy(Autonomy(AutonomyConfig(), policy=policy, strict=True))

    c0 = time.process_time()
    result = run_episode(seed, factory, EpisodeOptions(scenario, perception=perception))
    return result, time.process_time() - c0


def _physics(result: EpisodeResult, scenario: ScenarioConfig) -> float:
    """CPU seconds to re-fly the flight's physics under its recorded setpoints."""
    setup = draw_flight(scenario, result.seed)
    model = VehicleModel(setup.vehicle)
    rng = episode_rngs(result.seed).wind
    state = model.initial_state(
        north_m=setup.start_north_m, east_m=setup.start_east_m, yaw_rad=setup.start_yaw_rad, rng=rng
    )
    shell = AutopilotShell(model)
    steps = scenario.physics_rate_hz / scenario.camera_rate_hz
    c0 = time.process_time()
    for tick, sp in enumerate(result.log.setpoint, start=1):
        command = VelocityBody(float(sp[0]), float(sp[1]), float(sp[2]), float(sp[3]))
        state = model.advance(state, command, round(tick * steps) - state.step_index, rng)
        shell.after_step(state)
    return time.process_time() - c0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument(
        "--no-split", dest="split", action="store_false", help="leave the parts untimed"
    )
    args = ap.parse_args()
    scenario = DEFAULT_SCENARIO
    single_threaded_opencv()  # as helipad evaluate / compare-modes / train fly
    _time_aruco()
    if args.split:
        _time_parts()
    # Once per process, not per flight (helipad evaluate's workers pay it once for all
    # their flights): the world's floor texture and the detector's art checks.
    c0 = time.process_time()
    RenderedCameras(scenario, np.random.default_rng(0))
    setup_s = time.process_time() - c0
    rows: dict[str, list[tuple[float, float]]] = {
        "physics only": [],
        "truth perception": [],
        "rendered": [],
    }  # (simulated s, CPU s) per flight
    aruco_s = 0.0
    spent: dict[str, float] = {}
    aruco: dict[str, float] = {}
    calls: dict[str, float] = {}
    for seed in range(args.seeds):
        before = _Timed.spent_s
        _Split.reset()
        rendered, cpu_rendered = _fly(seed, scenario, "rendered")
        aruco_s += _Timed.spent_s - before
        for totals, parts in ((spent, _Split.spent), (aruco, _Split.aruco), (calls, _Split.calls)):
            for part, s in parts.items():
                totals[part] = totals.get(part, 0.0) + s
        truth, cpu_truth = _fly(seed, scenario, "truth")
        rows["rendered"].append((rendered.duration_s, cpu_rendered))
        rows["truth perception"].append((truth.duration_s, cpu_truth))
        rows["physics only"].append((rendered.duration_s, _physics(rendered, scenario)))
        print(
            f"seed {seed}: {rendered.outcome}, {rendered.duration_s:.1f} s simulated, "
            f"rendered {rendered.duration_s / cpu_rendered:.1f}x",
            flush=True,
        )
    print(
        f"# {platform.python_version()} {platform.machine()}; "
        f"{shlex.join([sys.executable, *sys.argv])}"
    )

    def rate(name: str) -> float:
        return sum(s for s, _ in rows[name]) / sum(c for _, c in rows[name])

    print(f"per-process setup (not in the rates): {setup_s:.2f} s CPU")
    base = rate("physics only")
    for name in rows:
        print(
            f"{name:<18} {rate(name):8.1f}x real time (CPU)   {rate(name) / base:7.3f} of physics"
        )
    simulated = sum(s for s, _ in rows["rendered"])
    cpu = sum(c for _, c in rows["rendered"])
    print(
        f"  of which ArUco decoding {aruco_s:.2f} s of {cpu:.2f} s CPU ({aruco_s / cpu:.0%}): "
        f"with everything else free {simulated / aruco_s:.1f}x"
    )
    if args.split:
        print(
            "where the rendered flights' CPU goes "
            "(CPU s, share, of which ArUco decoding, calls, ms a call):"
        )
        rest = cpu - sum(spent.values())
        others = "physics, autopilot shell, perception's and the flight's bookkeeping"
        for part, what in (*SPLIT, ("rest", others)):
            s = rest if part == "rest" else spent.get(part, 0.0)
            a, n = aruco.get(part, 0.0), int(calls.get(part, 0))
            each = f"{n:7d} {1e3 * s / n:6.2f} ms" if n else " " * 17
            print(f"  {part:<14} {s:7.2f} s {s / cpu:6.1%}  ArUco {a:6.2f} s {each}  {what}")
    print(f"goal rendered >= {GOAL:.0f}x: {'met' if rate('rendered') >= GOAL else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
