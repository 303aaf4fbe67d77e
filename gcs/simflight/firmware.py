"""``helipad fly --autopilot arducopter|px4-sih``: real firmware, its scene, the daemon.

Three processes beside this one, as a user would run them: the firmware SITL
(:class:`gcs.firmware.FirmwareSitl`, sped up, its own physics), the scene
(``python -m sim.sitl.scene``: the bundled world's two cameras rendered from the
firmware's simulated state and served as MJPEG, as ``helipad sitl`` serves them), and the
daemon (:func:`gcs.daemon.service.run_service`) flying the firmware over its real MAVLink
link and the scene's streams. The default scenario of ``--seed`` places the landing box
3–8 m from the firmware's home (the firmware's home is the scenario's start point); its
wind is flown by the firmware's own physics: ArduCopter the scenario's steady wind and
gusts, set by the scene as ``SIM_WIND_SPD``/``SIM_WIND_DIR`` on its clock
(:mod:`sim.sitl.firmware_wind` says why not ``SIM_WIND_TURB``), PX4 SIH its steady part
as ``SIH_WIND_N``/``SIH_WIND_E`` (SIH has no gusts). ArduCopter boots at
:data:`gcs.firmware.boost.BOOT_SPEED` until its EKF uses GPS, then flies at the flight's
speed (the summary's ``boot`` says so). The touchdown comes from the scene's
ground truth (the firmware's state): the first contact with the drawn box's top or the
floor, as neither firmware's physics has the box.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager
from dataclasses import replace
from pathlib import Path
from typing import Any

from gcs.config import ServiceConfig
from gcs.daemon.service import ServiceOptions, ServiceResult, run_service
from gcs.errors import UsageError
from gcs.firmware import Firmware, FirmwareError, FirmwareSitl
from gcs.firmware.boost import BOOT_SPEED, BootBoost, boosted_boot
from gcs.simflight.fly import (
    FlyOptions,
    FlySummary,
    SitlProcess,
    flight_scenario,
    fly_summary,
    keep_truth,
    scenario_fields,
    touchdown_finish,
)
from sim.closedloop.scenario import ScenarioConfig, draw_flight
from sim.sitl.firmware_wind import BOOT_PARAMS, WIND_UPDATE_S, wind_from
from sim.vehicle.wind import WindConfig

__all__ = ["AUTOPILOTS", "LinkVia", "firmware_params", "fly_firmware", "scene_command"]

# what sits on the wire between the daemon and the running firmware (a fault relay): entered
# once the firmware runs, it gives the URL the daemon connects to
LinkVia = Callable[[FirmwareSitl], AbstractAsyncContextManager[str]]

# the --autopilot names of the firmware, and the firmware folder each uses
AUTOPILOTS: dict[str, str] = {"arducopter": "ardupilot", "px4-sih": "px4"}
# ArduCopter needs ~42 s of its time for its EKF to use GPS before it sends a position:
# the connect timeout covers that many of the firmware's seconds beyond the configured one
_FIRMWARE_START_S = 90.0


def firmware_params(
    kind: str, opts: FlyOptions, gcs_sysid: int, precision_landing: bool = False
) -> tuple[dict[str, float], str]:
    """The boot parameters of a flight and what the summary says of its wind.

    ArduCopter: the scenario's steady wind (``SIM_WIND_DIR`` is where it blows from) at
    full strength at every height and no turbulence of its own
    (:data:`sim.sitl.firmware_wind.BOOT_PARAMS`; the scene sets the gusts on top while it
    flies), and its GCS failsafe watching this daemon (land after
    ``FS_GCS_TIMEOUT`` without its HEARTBEAT; ArduCopter 4.7 names the watched system
    ``MAV_GCS_SYSID``), as for the bundled ArduPilot; with ``precision_landing`` its
    precision landing on LANDING_TARGET from a companion computer (``PLND_ENABLED`` 1,
    ``PLND_TYPE`` 1; read at boot). PX4 SIH: the steady wind as ``SIH_WIND_N``/``SIH_WIND_E``,
    which name where the wind comes from (measured: +3 north tilts the hovering vehicle
    0.29 rad towards the north); SIH has no gusts. Its AUTO.PRECLAND needs no parameter
    (its MAVLink receiver hands a LOCAL_NED target to it).
    """
    wind = draw_flight(flight_scenario(opts), opts.seed).vehicle.wind
    north, east = wind.steady_north_m_s, wind.steady_east_m_s
    speed, from_deg = wind_from(north, east)
    if kind != "ardupilot":
        said = f"{speed:.2f} m/s from {from_deg:.0f} deg, steady (PX4 SIH_WIND_N/E; no gusts)"
        px4 = {"SIH_WIND_N": round(-north, 3), "SIH_WIND_E": round(-east, 3)}
        return px4, said if speed > 0 else "calm (PX4 SIH)"
    params = {
        "SIM_WIND_SPD": round(speed, 3),
        "SIM_WIND_DIR": round(from_deg, 1),
        **BOOT_PARAMS,
        "FS_GCS_ENABLE": 5.0,
        "MAV_GCS_SYSID": float(gcs_sysid),  # SYSID_MYGCS before ArduPilot 4.7
    }
    if precision_landing:
        params |= {"PLND_ENABLED": 1.0, "PLND_TYPE": 1.0}
    gusts = (
        f", gusts {wind.gust_sigma_m_s:g} m/s over {wind.gust_correlation_s:g} s "
        f"({wind.gust_model})"
        if wind.gust_sigma_m_s > 0
        else ""
    )
    said = (
        f"{speed:.2f} m/s from {from_deg:.0f} deg{gusts} (the scenario's, set as ArduCopter "
        f"SIM_WIND_SPD/DIR every {WIND_UPDATE_S:g} s of its clock; SIM_WIND_T 1, TURB 0)"
    )
    return params, said if speed > 0 or wind.gust_sigma_m_s > 0 else "calm (ArduCopter)"


def _flown_wind(kind: str, wind: WindConfig) -> WindConfig:
    """The wind the firmware flies: PX4 SIH the steady part only."""
    return wind if kind == "ardupilot" else replace(wind, gust_sigma_m_s=0.0)


def scene_command(sitl: FirmwareSitl, opts: FlyOptions, truth: Path) -> list[str]:
    """The scene process's command line: the firmware's state in, both cameras out."""
    setup = draw_flight(flight_scenario(opts), opts.seed)
    args = [
        sys.executable, "-m", "sim.sitl.scene",
        "--firmware", sitl.kind,
        "--port", str(sitl.truth_port),
        "--start-north", f"{setup.start_north_m:.4f}",
        "--start-east", f"{setup.start_east_m:.4f}",
        "--seed", str(opts.seed),
        "--realism" if opts.realism else "--no-realism",
        "--truth", str(truth),
    ]  # fmt: skip
    wind = _flown_wind(sitl.kind, setup.vehicle.wind)
    if sitl.kind == "ardupilot" and (wind.gust_sigma_m_s or wind.steady_north_m_s
                                     or wind.steady_east_m_s):  # fmt: skip
        args += ["--wind-north", f"{wind.steady_north_m_s:.4f}",
                 "--wind-east", f"{wind.steady_east_m_s:.4f}",
                 "--gusts", f"{wind.gust_sigma_m_s:g}",
                 "--gust-model", wind.gust_model if wind.gust_model != "none" else "gauss_markov",
                 "--gust-correlation", f"{wind.gust_correlation_s:g}"]  # fmt: skip
    return args


async def fly_firmware(
    cfg: ServiceConfig,
    opts: FlyOptions,
    service: ServiceOptions,
    work_dir: Path,
    firmware: Firmware,
    autopilot: str,
    *,
    params: dict[str, float] | None = None,
    link_via: LinkVia | None = None,
) -> tuple[FlySummary, ServiceResult]:
    """One flight of the default scenario against real firmware; the daemon flies it.
    ``params``: boot parameters besides the flight's own (they win); ``link_via``: the
    daemon's link goes through it instead of straight to the firmware."""
    truth_path = work_dir / "scene-truth.jsonl"
    setup = draw_flight(flight_scenario(opts), opts.seed)
    pad_n, pad_e = ScenarioConfig().pad_center_ne_m
    own, wind = firmware_params(firmware.kind, opts, cfg.link.sysid, cfg.link.precision_landing)
    params = own | (params or {})
    touchdown: dict[str, Any] = {}
    scene_said = ""
    # the scene process writes the truth file: a little longer to settle than the SITL's
    finish = touchdown_finish(
        truth_path,
        0.5 / opts.speed + 0.2,
        touchdown,
        (setup.start_north_m, setup.start_east_m),
        autopilot=autopilot,
        wind=wind,
        **scenario_fields(opts.seed, _flown_wind(firmware.kind, setup.vehicle.wind)),
    )

    sitl = FirmwareSitl(firmware, speed=opts.speed, workdir=None, params=params)
    try:
        await asyncio.to_thread(sitl.start)
    except FirmwareError as exc:
        raise UsageError(f"{autopilot}: {exc}") from None
    boost = BootBoost(max(BOOT_SPEED, opts.speed), opts.speed)
    try:
        async with contextlib.AsyncExitStack() as wire:
            await wire.enter_async_context(boosted_boot(sitl, boost))
            url = sitl.url if link_via is None else await wire.enter_async_context(link_via(sitl))
            scene = await wire.enter_async_context(
                SitlProcess(scene_command(sitl, opts, truth_path))
            )
            link = replace(cfg.link, connect=url)
            video = replace(cfg.video, forward=scene.urls["forward"], down=scene.urls["downward"])
            # the firmware's physics has no box: PX4 SIH's rangefinder reads the floor
            autonomy = replace(cfg.autonomy, rangefinder_sees_pad=False)
            flying = replace(cfg, link=link, video=video, autonomy=autonomy)
            service = replace(
                service,
                speed=opts.speed,
                max_flight_s=opts.max_flight_s,
                connect_timeout_s=cfg.link.connect_timeout_s + _FIRMWARE_START_S / opts.speed,
                pad_ne_m=(pad_n - setup.start_north_m, pad_e - setup.start_east_m),
                finish=finish,
            )
            result = await run_service(flying, service)
            await scene.stop()
            said = scene.stderr_tail.strip().splitlines()
            scene_said = said[-1] if said else ""
    finally:
        await asyncio.to_thread(sitl.stop)
    keep_truth(truth_path, result)  # the firmware's truth beside the flight's own logs
    summary = fly_summary(
        result,
        touchdown,
        personality=firmware.kind,
        seed=opts.seed,
        autopilot=autopilot,
        wind=wind,
        firmware=str(firmware.binary),
        scene=scene_said,
        precision_landing=cfg.link.precision_landing,
        boot=boost.said(),
    )
    return summary, result
