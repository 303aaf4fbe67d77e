"""Start a real firmware SITL as a child process, sped up, in a scratch working directory.

Where the firmware is: ``$HELIPAD_FIRMWARE``, else ``../shared/firmware`` beside the source
checkout. Either may name the folder holding ``ardupilot/`` and ``px4/``, one of those two
folders, or the binary itself (``arducopter``, ``bin/px4``). What is missing is one
:class:`FirmwareNotFound` line naming the path.

Ports (loopback on our side; both firmwares bind their listening sockets on every
address, which we cannot change):

- ArduCopter ``-I N``: MAVLink SERIAL0 on TCP 5760+10N (the vehicle's link; the SITL does
  not boot until something connects), SERIAL1 on TCP 5762+10N (the ground-truth link),
  SERIAL2 on 5763+10N (free), SERIAL5 on 5765+10N (the boot speed-up's,
  :mod:`gcs.firmware.boost`), RC in on UDP 5501+10N, simulator on UDP 9002/9003+10N.
- PX4 instance N (0..9): the API link sends to UDP 14540+N and listens on 14580+N; the SIH
  display link sends ``HIL_STATE_QUATERNION`` to UDP 19410+N; sysid N+1. One PX4 per
  instance (lock ``/tmp/px4_lock-N``).

The instance is chosen at random among those whose ports are free, so that parallel test
runs on one machine keep apart. Readiness is the firmware's listening socket appearing in
``/proc/net`` (connecting would use up ArduPilot's one waiting accept). Stopping is by PID:
SIGCONT (never leave it stopped), SIGTERM, then SIGKILL; the child also gets SIGTERM when
its parent dies (:func:`gcs.process.die_with_parent`).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Literal, Self

from gcs.process import die_with_parent

__all__ = [
    "Firmware",
    "FirmwareError",
    "FirmwareKind",
    "FirmwareNotFound",
    "FirmwareSitl",
    "default_location",
    "find_firmware",
]

FirmwareKind = Literal["ardupilot", "px4"]
ENV = "HELIPAD_FIRMWARE"
_REPO = Path(__file__).resolve().parents[2]
_ARDUPILOT_HOME = (-35.363261, 149.165230, 584.0, 353.0)  # lat, lon, alt AMSL, heading
_SPARE_SERIAL = 5  # ArduPilot's SERIAL5 on TCP 5765+10N (MAVLink2 by SERIAL5_PROTOCOL)
# PX4 without RC or joystick: stick input off, no manual-control-loss
# failsafe, and none for a lost ground-station link.
_PX4_NO_RC = {"COM_RC_IN_MODE": "4", "NAV_RCL_ACT": "0", "COM_RCL_EXCEPT": "7", "NAV_DLL_ACT": "0"}


class FirmwareError(RuntimeError):
    """The firmware could not be started (or stopped)."""


class FirmwareNotFound(FirmwareError, FileNotFoundError):
    """The firmware binary or a file it needs is not where it was looked for."""


@dataclass(frozen=True)
class Firmware:
    kind: FirmwareKind
    binary: Path
    data: Path  # ArduPilot: the defaults .parm file; PX4: its ROMFS ``etc`` folder


def default_location() -> Path:
    """``$HELIPAD_FIRMWARE``, else ``../shared/firmware`` beside the source checkout."""
    env = os.environ.get(ENV)
    return Path(env) if env else _REPO.parent / "shared" / "firmware"


def find_firmware(kind: FirmwareKind, location: Path | str | None = None) -> Firmware:
    """The ``kind`` firmware at ``location`` (default :func:`default_location`)."""
    origin = f"from ${ENV}" if location is None and os.environ.get(ENV) else "looked for"
    where = Path(location) if location is not None else default_location()
    hint = f"set {ENV} to the firmware folder or the {kind} binary"
    if not where.exists():
        raise FirmwareNotFound(f"{kind} firmware: {where} ({origin}) does not exist; {hint}")
    if where.is_dir() and (where / kind).is_dir():
        where = where / kind
    if kind == "ardupilot":
        binary = where if where.is_file() else where / "arducopter"
        data = binary.parent / "copter.parm"
    else:
        binary = where if where.is_file() else where / "bin" / "px4"
        data = binary.parent.parent / "etc"
    for needed in (binary, data):
        if not needed.exists():
            raise FirmwareNotFound(f"{kind} firmware: no {needed} ({origin} {where}); {hint}")
    if not os.access(binary, os.X_OK):
        raise FirmwareNotFound(f"{kind} firmware: {binary} is not executable")
    return Firmware(kind, binary, data)


def _px4_clients(binary: Path, into: Path) -> Path:
    """A private ``bin`` of PX4: ``px4`` and every ``px4-<module>`` client as symlinks.

    PX4's startup script runs its modules as ``px4-<module>`` commands found beside the
    binary, each a symlink to ``px4`` (which acts by the name it is called by). A copy of
    the firmware folder that turned those symlinks into small text files (``px4``, not
    executable) fails every one with "Permission denied" and never boots; symlinks of our
    own make either copy work."""
    shutil.rmtree(into, ignore_errors=True)  # a workdir used before
    into.mkdir(parents=True)
    (into / "px4").symlink_to(binary)
    for entry in binary.parent.iterdir():
        if entry.name.startswith("px4-") and entry.name.endswith(".sh"):
            shutil.copy(entry, into / entry.name)
        elif entry.name.startswith("px4-"):
            (into / entry.name).symlink_to("px4")
    return into / "px4"


def _port_free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _bound(port: int, proto: Literal["tcp", "udp"]) -> bool:
    """Some socket on this machine is bound to ``port`` (TCP: listening), from /proc/net."""
    for table in (f"/proc/net/{proto}", f"/proc/net/{proto}6"):
        with contextlib.suppress(OSError), open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                local, state = cols[1], cols[3]
                if int(local.rsplit(":", 1)[1], 16) == port and (proto == "udp" or state == "0A"):
                    return True
    return False


def _px4_lock_free(instance: int) -> bool:
    path = Path(f"/tmp/px4_lock-{instance}")
    if not path.exists():
        return True
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    finally:
        os.close(fd)  # closing releases our probe's lock
    return True


@dataclass
class FirmwareSitl:
    """``with FirmwareSitl(find_firmware("px4"), speed=4) as sitl:`` — one running SITL.

    ``url`` is the vehicle's connection URL, ``truth_port`` where the simulator's state can
    be had (see :mod:`gcs.firmware.truth`), ``system_id`` the autopilot's MAVLink id.
    """

    firmware: Firmware
    speed: float = 1.0  # simulated seconds per wall second
    boot_timeout_s: float = 20.0
    workdir: Path | None = None  # None: a fresh scratch folder, removed on stop
    # parameters set at boot: ArduPilot in a second ``--defaults`` file, PX4 through its
    # ``PX4_PARAM_<NAME>`` environment (e.g. ArduPilot's SIM_WIND_SPD for a windy flight)
    params: dict[str, float] = field(default_factory=dict)
    instance: int = -1
    proc: subprocess.Popen[bytes] | None = None
    _scratch: Path | None = field(default=None, repr=False)

    # -- ports ------------------------------------------------------------------------
    @property
    def kind(self) -> FirmwareKind:
        return self.firmware.kind

    @property
    def url(self) -> str:
        if self.kind == "ardupilot":
            return f"tcp:127.0.0.1:{5760 + 10 * self.instance}"
        return f"udpin:127.0.0.1:{14540 + self.instance}"

    @property
    def truth_port(self) -> int:
        """ArduPilot: its SERIAL1 MAVLink TCP port; PX4: where SIH sends HIL_STATE_*."""
        if self.kind == "ardupilot":
            return 5762 + 10 * self.instance
        return 19410 + self.instance

    @property
    def spare_port(self) -> int:
        """ArduPilot: its SERIAL5 MAVLink TCP port, ours alone (SERIAL0 is the vehicle's,
        SERIAL1 the truth's, SERIAL2 free for anyone else's)."""
        return 5760 + _SPARE_SERIAL + 10 * self.instance

    @property
    def system_id(self) -> int:
        return 1 if self.kind == "ardupilot" else self.instance + 1

    @property
    def scratch(self) -> Path | None:
        """The working directory of the running firmware (its files and ``firmware.log``)."""
        return self._scratch

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    def _ports_free(self, n: int) -> bool:
        tcp, udp = socket.SOCK_STREAM, socket.SOCK_DGRAM
        if self.kind == "ardupilot":
            base = 10 * n
            ports = [(5760 + base, tcp), (5762 + base, tcp), (5763 + base, tcp),
                     (5760 + _SPARE_SERIAL + base, tcp),
                     (5501 + base, udp), (9002 + base, udp), (9003 + base, udp)]  # fmt: skip
        else:
            ports = [(p + n, udp) for p in (14540, 14580, 18570, 14280, 13030, 19410, 19450)]
            if not _px4_lock_free(n):
                return False
        return all(_port_free(p, k) for p, k in ports)

    def _candidates(self) -> list[int]:
        pool = list(range(1, 40)) if self.kind == "ardupilot" else list(range(10))
        random.shuffle(pool)
        return [n for n in pool if self._ports_free(n)]

    # -- lifetime ---------------------------------------------------------------------
    def _command(self) -> tuple[list[str], dict[str, str]]:
        fw, env = self.firmware, dict(os.environ)
        if self.kind == "ardupilot":
            home = ",".join(str(v) for v in _ARDUPILOT_HOME)
            assert self._scratch is not None
            extra = self._scratch / "helipad.parm"
            params = {f"SERIAL{_SPARE_SERIAL}_PROTOCOL": 2.0} | self.params
            extra.write_text("".join(f"{k} {v:g}\n" for k, v in params.items()))
            defaults = f"{fw.data},{extra}"
            cmd = [str(fw.binary), "--model", "quad", "--speedup", f"{self.speed:g}",
                   "--defaults", defaults, f"-I{self.instance}", "--home", home,
                   f"--serial5=tcp:{_SPARE_SERIAL}"]  # fmt: skip
            return cmd, env
        env |= {"PX4_SIM_MODEL": "sihsim_quadx", "HEADLESS": "1"}
        env |= {f"PX4_PARAM_{name}": value for name, value in _PX4_NO_RC.items()}
        env |= {f"PX4_PARAM_{name}": f"{value:g}" for name, value in self.params.items()}
        if self.speed != 1.0:
            env["PX4_SIM_SPEED_FACTOR"] = f"{self.speed:g}"
        assert self._scratch is not None
        binary = _px4_clients(fw.binary, self._scratch / "bin")
        cmd = [str(binary), "-d", "-i", str(self.instance), "-w", str(self._scratch),
               str(fw.data)]  # fmt: skip
        return cmd, env

    def start(self) -> Self:
        if self.kind == "px4" and self.speed != 1.0 and shutil.which("bc") is None:
            raise FirmwareError("PX4 SITL faster than real time needs `bc` on PATH (rcS uses it)")
        errors: list[str] = []
        for n in self._candidates()[:3]:
            self.instance = n
            try:
                self._start_once()
                return self
            except FirmwareError as exc:
                errors.append(str(exc))
                self.stop()
        raise FirmwareError("; ".join(errors) or f"{self.kind} SITL: no free instance")

    def _start_once(self) -> None:
        if self.workdir is not None:
            self._scratch = self.workdir / f"{self.kind}-{self.instance}"
            self._scratch.mkdir(parents=True, exist_ok=True)
        else:
            self._scratch = Path(tempfile.mkdtemp(prefix=f"helipad-{self.kind}-{self.instance}-"))
        cmd, env = self._command()
        with open(self._scratch / "firmware.log", "wb") as out:
            self.proc = subprocess.Popen(
                cmd, cwd=self._scratch, env=env, stdin=subprocess.DEVNULL, stdout=out,
                stderr=subprocess.STDOUT, preexec_fn=die_with_parent,
            )  # fmt: skip
        proto: Literal["tcp", "udp"] = "tcp" if self.kind == "ardupilot" else "udp"
        port = 5760 + 10 * self.instance if self.kind == "ardupilot" else 14580 + self.instance
        deadline = time.monotonic() + self.boot_timeout_s
        while not _bound(port, proto):
            if self.proc.poll() is not None:
                raise FirmwareError(
                    f"{self.kind} SITL instance {self.instance} exited with "
                    f"{self.proc.returncode}: {self.log_tail(400)}"
                )
            if time.monotonic() > deadline:
                raise FirmwareError(
                    f"{self.kind} SITL instance {self.instance}: no {proto} port {port} "
                    f"in {self.boot_timeout_s:g} s: {self.log_tail(400)}"
                )
            time.sleep(0.05)

    def log_tail(self, chars: int = 2000) -> str:
        """The end of the firmware's own output (its stdout and stderr)."""
        if self._scratch is None:
            return ""
        with contextlib.suppress(OSError):
            text = (self._scratch / "firmware.log").read_bytes()[-chars:]
            return text.decode(errors="replace").strip().replace("\n", " | ")
        return ""

    def pause(self) -> None:
        """Freeze the firmware (SIGSTOP): its link goes silent, its simulated time stops."""
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGSTOP)

    def resume(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGCONT)

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """Stop it by PID (SIGCONT, SIGTERM, SIGKILL after ``timeout_s``); its exit status."""
        proc, code = self.proc, None
        if proc is not None:
            if proc.poll() is None:
                self.resume()
                proc.terminate()
                try:
                    proc.wait(timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout_s)
            code = proc.returncode
        if self.workdir is None and self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
        self._scratch = None
        return code

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()
