"""The keys of a real drone's eyes: ``[video] forward_calibration`` / ``down_calibration``
and ``[marker] pad_size_m`` / ``wall_height_m``: defaults, file, environment and flags,
validation that says how to fix a value, and the TOML round trip."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.config import (
    ConfigError,
    MarkerSection,
    ServiceConfig,
    default_toml,
    load_config,
    resolve_config,
    to_toml,
)


def test_the_defaults_are_the_sitl_cameras_and_box() -> None:
    cfg = ServiceConfig()
    assert cfg.video.forward_calibration is None and cfg.video.down_calibration is None
    assert cfg.marker == MarkerSection(pad_size_m=0.5, wall_height_m=0.3)
    text = default_toml()
    assert (
        "\n[marker]\n# side of the printed pad art, m (helipad marker --size-m)\npad_size_m = 0.5\n"
        in text
    )
    assert 'the SITL camera)\nforward_calibration = ""\n' in text
    assert 'the SITL camera)\ndown_calibration = ""\n' in text


def test_file_env_and_flag_set_the_keys_with_their_origins(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        '[video]\nforward_calibration = "~/cams/front.yaml"\n[marker]\npad_size_m = 0.8\n'
    )
    env = {"HELIPAD_VIDEO_DOWN_CALIBRATION": "/etc/helipad/bottom.json",
           "HELIPAD_MARKER_WALL_HEIGHT_M": "0.28"}  # fmt: skip
    resolved = resolve_config(path, env, {"marker.pad_size_m": None})
    cfg = resolved.config
    assert cfg.video.forward_calibration == Path.home() / "cams" / "front.yaml"
    assert cfg.video.down_calibration == Path("/etc/helipad/bottom.json")
    assert cfg.marker == MarkerSection(pad_size_m=0.8, wall_height_m=0.28)
    assert resolved.origins["video.forward_calibration"] == f"file {path}"
    assert resolved.origins["marker.wall_height_m"] == "env HELIPAD_MARKER_WALL_HEIGHT_M"
    assert resolved.origins["marker.pad_size_m"] == f"file {path}"  # None: flag not given

    # the environment overrides the file, a flag both; "" unsets a calibration
    env = {"HELIPAD_VIDEO_FORWARD_CALIBRATION": "", "HELIPAD_MARKER_PAD_SIZE_M": "0.6"}
    flags = {"marker.pad_size_m": "0.7", "video.down_calibration": "cam.xml"}
    cfg = load_config(path, env, flags)
    assert cfg.video.forward_calibration is None
    assert cfg.video.down_calibration == Path("cam.xml")
    assert cfg.marker.pad_size_m == 0.7


def test_the_keys_round_trip_through_toml(tmp_path: Path) -> None:
    flags = {"video.forward_calibration": "/data/front.yml", "marker.pad_size_m": 1.2,
             "marker.wall_height_m": 0.42}  # fmt: skip
    cfg = load_config(None, {}, flags)
    path = tmp_path / "again.toml"
    path.write_text(to_toml(cfg))
    assert load_config(path, {}, {}) == cfg
    assert 'forward_calibration = "/data/front.yml"' in path.read_text()


@pytest.mark.parametrize(
    ("toml", "expect"),
    [
        (
            "[video]\nforward_calibration = 'camera.txt'\n",
            r"\[video\] forward_calibration = '\S*/camera.txt': give a calibration file ending in "
            r"\.yaml, \.yml, \.json, \.xml \(write one: helipad calibrate",
        ),
        ("[video]\ndown_calibration = 3\n", r"down_calibration: must be a path \(text\), got 3"),
        ("[marker]\npad_size_m = 0\n", r"pad_size_m = 0.0 is out of range: use 0.05\.\.10"),
        ("[marker]\npad_size_m = 'big'\n", r"pad_size_m = 'big': must be a number"),
        (
            "[marker]\npad_size_m = 0.8\nwall_height_m = 1.0\n",
            r"wall_height_m = 1.0 does not fit a 0.8 m pad: use 0.08\.\.0.8 m \(the default "
            r"box's proportion gives 0.48 m; helipad marker prints walls this high\)",
        ),
        ("[marker]\npad_sise_m = 1\n", r"unknown key 'pad_sise_m' in \[marker\] \(did you mean"),
        ("[markers]\npad_size_m = 1\n", r"unknown section \[markers\] \(did you mean 'marker'\?\)"),
    ],
)  # fmt: skip
def test_bad_values_say_where_and_how_to_fix(tmp_path: Path, toml: str, expect: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(ConfigError, match=expect) as info:
        load_config(path, {}, {})
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_bad_values_from_env_and_flags_name_their_origin() -> None:
    with pytest.raises(
        ConfigError,
        match=r"^environment variable HELIPAD_MARKER_PAD_SIZE_M = 'x': must be a number",
    ):
        load_config(None, {"HELIPAD_MARKER_PAD_SIZE_M": "x"}, {})
    with pytest.raises(
        ConfigError, match=r"^environment variable HELIPAD_VIDEO_DOWN_CALIBRATION: .*ending in"
    ):
        load_config(None, {"HELIPAD_VIDEO_DOWN_CALIBRATION": "bottom.png"}, {})
    with pytest.raises(ConfigError, match=r"^flag: \[marker\] wall_height_m = 0.01 does not fit"):
        load_config(None, {}, {"marker.wall_height_m": "0.01"})


def test_a_small_pad_with_the_default_walls_says_what_to_set() -> None:
    # the default walls (0.3 m, the SITL box) do not fit a 0.25 m pad: the message names
    # the key to set and a value in the default box's proportion
    with pytest.raises(ConfigError, match=r"wall_height_m = 0.3 does not fit a 0.25 m pad.*0.15 m"):
        load_config(None, {"HELIPAD_MARKER_PAD_SIZE_M": "0.25"}, {})


def test_a_files_relative_paths_are_relative_to_its_folder(tmp_path: Path) -> None:
    """/etc/helipad/helipad.toml saying `front.yaml` means /etc/helipad/front.yaml, wherever
    the daemon was started; a path from the environment or a flag stays as given."""
    folder = tmp_path / "etc" / "helipad"
    folder.mkdir(parents=True)
    conf = folder / "helipad.toml"
    conf.write_text(
        "[video]\nforward_calibration = 'front.yaml'\ndown_calibration = '/abs/bottom.yaml'\n"
        "[logging]\nroot = 'flights'\n"
    )
    cfg = load_config(conf, {}, {})
    assert cfg.video.forward_calibration == folder / "front.yaml"
    assert cfg.video.down_calibration == Path("/abs/bottom.yaml")
    assert cfg.logging.root == folder / "flights"
    env = {"HELIPAD_VIDEO_FORWARD_CALIBRATION": "here.yaml"}
    assert load_config(conf, env, {}).video.forward_calibration == Path("here.yaml")
    flag = {"video.forward_calibration": "there.yaml"}
    assert load_config(conf, {}, flag).video.forward_calibration == Path("there.yaml")
    home = load_config(None, {}, {}).logging.root
    conf.write_text("[logging]\nroot = '~/flights'\n")  # ~ is not relative
    assert load_config(conf, {}, {}).logging.root in (
        Path("~/flights"),
        Path("~/flights").expanduser(),
    )
    assert home == ServiceConfig().logging.root
