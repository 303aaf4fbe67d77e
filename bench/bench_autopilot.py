"""The MAVLink autopilot personality's speed: simulated seconds per wall second.

    .venv/bin/python bench/bench_autopilot.py

Steps an ``AutopilotLink`` (codec + personality + vehicle model) at the SITL's 50 Hz tick
for 120 simulated seconds with nothing arriving (telemetry only) and reports × real time
and the share of one core the 1× SITL would need for this part.
"""

from __future__ import annotations

import time

from sim.autopilot import Autopilot, AutopilotLink


def main() -> None:
    print("command: .venv/bin/python bench/bench_autopilot.py")
    for personality in ("px4", "ardupilot"):
        link = AutopilotLink(Autopilot(personality))
        sim_s, dt = 120.0, 1.0 / 50.0
        t0 = time.process_time()
        n_bytes = 0
        for tick in range(int(sim_s / dt)):
            n_bytes += sum(len(f) for f in link.step(tick * dt))
        cpu = time.process_time() - t0
        print(f"{personality:9s} {sim_s / cpu:7.0f}× real time, {100 * cpu / sim_s:5.2f} % of a "
              f"core at 1×, {n_bytes / sim_s / 1000:.1f} kB/s of telemetry")  # fmt: skip


if __name__ == "__main__":
    main()
