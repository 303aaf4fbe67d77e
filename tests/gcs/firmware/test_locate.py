"""Where the firmware is found (``gcs.firmware.find_firmware``): the top folder, a
firmware's own folder or its binary, ``$HELIPAD_FIRMWARE`` first; what is missing is one
line naming it."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.firmware import FirmwareNotFound, default_location, find_firmware


def _tree(root: Path) -> Path:
    ap, px4 = root / "ardupilot", root / "px4"
    (px4 / "bin").mkdir(parents=True)
    (px4 / "etc").mkdir()
    ap.mkdir()
    for binary in (ap / "arducopter", px4 / "bin" / "px4"):
        binary.write_text("#!/bin/sh\n")
        binary.chmod(0o755)
    (ap / "copter.parm").write_text("FRAME_CLASS 1\n")
    return root


@pytest.mark.parametrize("where", [".", "ardupilot", "ardupilot/arducopter"])
def test_ardupilot_from_the_folder_or_the_binary(tmp_path: Path, where: str) -> None:
    fw = find_firmware("ardupilot", _tree(tmp_path) / where)
    assert fw.binary == tmp_path / "ardupilot" / "arducopter"
    assert fw.data == tmp_path / "ardupilot" / "copter.parm"


@pytest.mark.parametrize("where", [".", "px4", "px4/bin/px4"])
def test_px4_from_the_folder_or_the_binary(tmp_path: Path, where: str) -> None:
    fw = find_firmware("px4", _tree(tmp_path) / where)
    assert (fw.binary, fw.data) == (tmp_path / "px4" / "bin" / "px4", tmp_path / "px4" / "etc")


def test_the_environment_names_the_location(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HELIPAD_FIRMWARE", str(_tree(tmp_path)))
    assert default_location() == tmp_path
    assert find_firmware("px4").kind == "px4"
    monkeypatch.delenv("HELIPAD_FIRMWARE")
    assert default_location() == Path(__file__).resolve().parents[3].parent / "shared" / "firmware"


def test_missing_firmware_is_one_line_naming_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HELIPAD_FIRMWARE", str(tmp_path / "nowhere"))
    with pytest.raises(
        FirmwareNotFound, match=r"nowhere \(from \$HELIPAD_FIRMWARE\) does not exist"
    ):
        find_firmware("ardupilot")
    _tree(tmp_path)
    (tmp_path / "ardupilot" / "copter.parm").unlink()
    with pytest.raises(FirmwareNotFound, match=r"no .*ardupilot/copter\.parm") as err:
        find_firmware("ardupilot", tmp_path)
    assert "\n" not in str(err.value)
