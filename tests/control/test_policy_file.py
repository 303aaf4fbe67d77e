"""control.policy_file: round trips, the documented format, damage, mismatches, atomicity."""

from __future__ import annotations

import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import control.policy_file
from control.policy_file import (
    FORMAT,
    FORMAT_VERSION,
    PolicyFileCorrupt,
    PolicyFileError,
    PolicyFileMismatch,
    PolicyFileNotFound,
    load_policy,
    save_policy,
)

TRAILER = b"helipad-policy sha256:"
RESERVED = {"format", "format_version", "helipad_version", "manifest"}
SEED = 20240611  # fixed seed for every numpy draw in this file

WORLD = {"name": "windy-hill", "size": [10, 10], "wind_m_s": 3.5, "hazards": {"cliff": True}}


def sample_arrays() -> dict[str, np.ndarray[Any, Any]]:
    rng = np.random.default_rng(SEED)
    return {
        "q": rng.normal(size=(7, 4)),
        "visits": rng.integers(-(2**40), 2**40, size=9, dtype=np.int64),
        "mask": rng.random(6) < 0.5,
        "scalar": np.array(3.25),
        "empty": np.zeros((0, 3), dtype=np.float32),
        "actor/w0": np.asfortranarray(rng.normal(size=(3, 5))),
        "strided": rng.normal(size=(4, 6))[::-1, ::2],
        "big_endian": np.arange(4, dtype=">i4"),
        "complex": np.array([1 + 2j, -0.5j], dtype=np.complex64),
        "nan_inf": np.array([np.nan, np.inf, -np.inf, -0.0]),
    }


def sample_meta() -> dict[str, Any]:
    return {
        "algorithm": "moq",
        "n_states": 100,
        "config": {"alpha": 0.1, "gamma": 0.95, "schedule": {"kind": "linear", "steps": [1, 2]}},
        "world": WORLD,
        "objectives": ["reach", "energy", "safety"],
        "weights": [0.5, 0.25, 0.25],
        "trained_utc": "2024-06-11T10:00:00Z",
        "note": None,
    }


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    return save_policy(tmp_path / "agent.policy", sample_arrays(), sample_meta())


def assert_bit_exact(got: np.ndarray[Any, Any], want: np.ndarray[Any, Any]) -> None:
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()  # compares NaN payloads and -0.0 too


def repack(path: Path, edit: Callable[[dict[str, bytes]], None]) -> None:
    """Re-encode ``path`` per the documented format (valid trailer) after ``edit``ing members."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    edit(members)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, blob in members.items():
            archive.writestr(name, blob)
        archive.comment = TRAILER + b"0" * 64
    body = buffer.getvalue()[:-64]
    path.write_bytes(body + hashlib.sha256(body).hexdigest().encode())


def edit_meta(change: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, bytes]], None]:
    def edit(members: dict[str, bytes]) -> None:
        meta = json.loads(members["meta.json"])
        change(meta)
        members["meta.json"] = json.dumps(meta).encode()

    return edit


# -- round trips ------------------------------------------------------------------------------


def test_round_trip_is_bit_exact_with_nested_meta(saved: Path) -> None:
    policy = load_policy(saved, algorithm="moq", require={"n_states": 100, "world": WORLD})
    want = sample_arrays()
    assert sorted(policy.arrays) == sorted(want)
    for name, array in want.items():
        assert_bit_exact(policy.arrays[name], array)
        assert not policy.arrays[name].flags.writeable
    assert {k: v for k, v in policy.meta.items() if k not in RESERVED} == sample_meta()
    assert policy.meta["format"] == FORMAT and policy.meta["format_version"] == FORMAT_VERSION
    assert isinstance(policy.meta["helipad_version"], str)
    assert policy.meta["manifest"]["q"]["dtype"] == "<f8"
    assert policy.meta["manifest"]["q"]["shape"] == [7, 4]


def test_loaded_arrays_are_read_only(saved: Path) -> None:
    with pytest.raises(ValueError, match="read-only"):
        load_policy(saved).arrays["q"][0, 0] = 1.0


def test_numpy_scalars_tuples_and_no_arrays(tmp_path: Path) -> None:
    path = save_policy(tmp_path / "p", {"x": np.float32(1.5)}, {"algorithm": "a", "t": (1, 2)})
    policy = load_policy(path, require={"t": (1, 2)})
    assert_bit_exact(policy.arrays["x"], np.array(1.5, dtype=np.float32))
    assert policy.meta["t"] == [1, 2]
    empty = load_policy(save_policy(tmp_path / "e", {}, {"algorithm": "a"}))
    assert empty.arrays == {} and empty.meta["manifest"] == {}


def test_saving_is_reproducible(tmp_path: Path) -> None:
    first = save_policy(tmp_path / "a", sample_arrays(), sample_meta()).read_bytes()
    second = save_policy(tmp_path / "b", sample_arrays(), dict(reversed(sample_meta().items())))
    assert second.read_bytes() == first


JSON_LEAVES = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8)
)
JSON_VALUES = st.recursive(
    JSON_LEAVES,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner),
    max_leaves=10,
)
DTYPES = (
    hnp.boolean_dtypes()
    | hnp.integer_dtypes(endianness="?")
    | hnp.unsigned_integer_dtypes(endianness="?")
    | hnp.floating_dtypes(endianness="?")
    | hnp.complex_number_dtypes(endianness="?")
)
ARRAYS = hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))
NAMES = st.from_regex(r"[a-z_][a-z0-9_.-]{0,6}(/[a-z0-9_][a-z0-9_]{0,4})?", fullmatch=True)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    arrays=st.dictionaries(NAMES, ARRAYS, max_size=4),
    extra=st.dictionaries(st.text(max_size=8).filter(lambda k: k not in RESERVED), JSON_VALUES),
)
def test_any_arrays_and_json_meta_round_trip(
    arrays: dict[str, np.ndarray[Any, Any]], extra: dict[str, Any]
) -> None:
    meta = {**extra, "algorithm": "gpfmorl"}
    with tempfile.TemporaryDirectory() as directory:
        policy = load_policy(save_policy(Path(directory) / "p", arrays, meta))
    assert sorted(policy.arrays) == sorted(arrays)
    for name, array in arrays.items():
        assert_bit_exact(policy.arrays[name], array)
    assert {k: v for k, v in policy.meta.items() if k not in RESERVED} == meta


def test_file_is_the_documented_zip(saved: Path) -> None:
    data = saved.read_bytes()
    assert data[-86:-64] == TRAILER
    assert hashlib.sha256(data[:-64]).hexdigest().encode() == data[-64:]
    with zipfile.ZipFile(saved) as archive:
        names = archive.namelist()
        assert names == ["meta.json"] + [f"arrays/{n}.npy" for n in sorted(sample_arrays())]
        meta = json.loads(archive.read("meta.json"))
        for name, array in sample_arrays().items():
            blob = archive.read(f"arrays/{name}.npy")
            assert meta["manifest"][name]["sha256"] == hashlib.sha256(blob).hexdigest()
            assert_bit_exact(np.load(io.BytesIO(blob), allow_pickle=False), array)
    repack(saved, lambda members: None)  # an independent writer of the format
    assert load_policy(saved).meta["algorithm"] == "moq"


# -- damaged and foreign files ------------------------------------------------------------------


def test_truncation_at_every_offset_is_corrupt(saved: Path) -> None:
    # Shrink one file in place (os.truncate), byte by byte: rewriting a file from zero each
    # time is ~100x slower on ext4, which flushes files that are truncated to zero and rewritten.
    size = saved.stat().st_size
    for offset in range(size - 1, -1, -1):
        os.truncate(saved, offset)
        with pytest.raises(PolicyFileCorrupt) as excinfo:
            load_policy(saved)
        assert str(saved) in str(excinfo.value), offset


def test_flipped_byte_anywhere_is_corrupt(saved: Path) -> None:
    data = saved.read_bytes()
    with open(saved, "r+b") as stream:
        for offset, byte in enumerate(data):
            stream.seek(offset)
            stream.write(bytes([byte ^ 0x10]))
            stream.flush()
            with pytest.raises(PolicyFileCorrupt):
                load_policy(saved)
            stream.seek(offset)
            stream.write(bytes([byte]))
    assert load_policy(saved).meta["algorithm"] == "moq"


def test_flipped_byte_in_array_data_is_corrupt(tmp_path: Path) -> None:
    values = np.arange(1000, dtype=np.float64)
    path = tmp_path / "stored.policy"
    save_policy(path, {"v": values}, {"algorithm": "q"})

    def flip_in_array(members: dict[str, bytes]) -> None:
        blob = bytearray(members["arrays/v.npy"])
        blob[-8] ^= 0x01  # a flipped bit in the last float, header left intact
        members["arrays/v.npy"] = bytes(blob)

    repack(path, flip_in_array)
    with pytest.raises(PolicyFileCorrupt, match=r"array 'v' fails its sha256 check"):
        load_policy(path)


NOT_POLICIES = {
    "png": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(50),
    "text": b"alpha=0.1\ngamma=0.95\n",
    "empty": b"",
    "npy": b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }",
}


@pytest.mark.parametrize("kind", sorted(NOT_POLICIES))
def test_not_a_policy_file_is_corrupt(tmp_path: Path, kind: str) -> None:
    path = tmp_path / f"file.{kind}"
    path.write_bytes(NOT_POLICIES[kind])
    with pytest.raises(PolicyFileCorrupt, match="not a helipad policy file"):
        load_policy(path)


def test_plain_zip_is_corrupt(tmp_path: Path) -> None:
    path = tmp_path / "other.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("meta.json", json.dumps({"format": FORMAT, "format_version": 1}))
    with pytest.raises(PolicyFileCorrupt, match="no checksum trailer"):
        load_policy(path)


def drop_member(name: str) -> Callable[[dict[str, bytes]], None]:
    def edit(members: dict[str, bytes]) -> None:
        del members[name]

    return edit


def set_meta(key: str, value: object) -> Callable[[dict[str, bytes]], None]:
    return edit_meta(lambda meta: meta.__setitem__(key, value))


def set_entry(key: str, value: object) -> Callable[[dict[str, bytes]], None]:
    return edit_meta(lambda meta: meta["manifest"]["q"].__setitem__(key, value))


def set_raw_meta(raw: bytes) -> Callable[[dict[str, bytes]], None]:
    return lambda members: members.__setitem__("meta.json", raw)


CRAFTED = {
    "missing array": (drop_member("arrays/q.npy"), "array 'q' listed in meta.json is missing"),
    "no meta.json": (drop_member("meta.json"), "without meta.json"),
    "unlisted member": (lambda m: m.__setitem__("x.bin", b"1"), "unlisted members"),
    "meta not json": (set_raw_meta(b"{not json"), "damaged"),
    "meta with NaN": (set_raw_meta(b'{"format": NaN}'), "damaged"),
    "meta not object": (set_raw_meta(b"[1, 2]"), "not a policy file"),
    "foreign format": (set_meta("format", "keras"), "not a policy file"),
    "bad version": (set_meta("format_version", "1"), "invalid format_version"),
    "no algorithm": (edit_meta(lambda meta: meta.pop("algorithm")), "no 'algorithm'"),
    "no manifest": (edit_meta(lambda meta: meta.pop("manifest")), "malformed array manifest"),
    "bad shape": (set_entry("shape", [-1, 4]), "malformed array manifest"),
    "bad digest": (set_entry("sha256", "abc"), "malformed array manifest"),
    "wrong digest": (set_entry("sha256", "0" * 64), "fails its sha256 check"),
    "wrong dtype": (set_entry("dtype", "<f4"), "does not match its manifest entry"),
    "wrong shape": (set_entry("shape", [4, 7]), "does not match its manifest entry"),
}


@pytest.mark.parametrize("case", sorted(CRAFTED))
def test_crafted_inconsistent_files_are_corrupt(saved: Path, case: str) -> None:
    edit, message = CRAFTED[case]
    repack(saved, edit)
    with pytest.raises(PolicyFileCorrupt, match=message) as excinfo:
        load_policy(saved)
    assert str(excinfo.value).startswith(f"{saved}: ")
    assert "\n" not in str(excinfo.value)


def test_missing_file_is_not_found(tmp_path: Path) -> None:
    path = tmp_path / "never-trained.policy"
    with pytest.raises(PolicyFileNotFound, match="no such policy file") as excinfo:
        load_policy(path)
    assert str(path) in str(excinfo.value) and excinfo.value.path == path


# -- mismatches -------------------------------------------------------------------------------


def test_future_format_version_is_mismatch(saved: Path) -> None:
    repack(saved, set_meta("format_version", FORMAT_VERSION + 1))
    with pytest.raises(PolicyFileMismatch, match="upgrade helipad-gcs") as excinfo:
        load_policy(saved)
    assert excinfo.value.key == "format_version" and excinfo.value.actual == FORMAT_VERSION + 1


def test_wrong_algorithm_is_mismatch(saved: Path) -> None:
    with pytest.raises(PolicyFileMismatch) as excinfo:
        load_policy(saved, algorithm="gpfmorl")
    error = excinfo.value
    assert (error.key, error.expected, error.actual) == ("algorithm", "gpfmorl", "moq")
    assert str(error) == (
        f'{saved}: policy was trained for algorithm="moq" but "gpfmorl" was requested; '
        "retrain it, or load a policy trained for that algorithm"
    )


def test_require_names_the_first_difference_in_a_nested_dict(saved: Path) -> None:
    other_world = {**WORLD, "name": "random-walk"}
    with pytest.raises(PolicyFileMismatch) as excinfo:
        load_policy(saved, require={"world": other_world})
    assert 'trained for world.name="windy-hill" but "random-walk" was requested' in str(
        excinfo.value
    )
    assert excinfo.value.expected == other_world and excinfo.value.actual == WORLD
    with pytest.raises(PolicyFileMismatch, match=r"world\.wind_m_s=3\.5 but \(absent\)"):
        load_policy(saved, require={"world": {k: v for k, v in WORLD.items() if k != "wind_m_s"}})


@pytest.mark.parametrize(
    ("require", "message"),
    [
        ({"n_states": 64}, "trained for n_states=100 but 64 was requested"),
        ({"weights": [1.0, 0.0, 0.0]}, r"trained for weights=\[0.5, 0.25, 0.25\] but \[1.0"),
        ({"seed": 7}, "metadata has no 'seed', but seed=7 was required"),
        ({"n_states": 100, "config": {"alpha": 0.1}}, "config.gamma=0.95 but \\(absent\\)"),
        ({"config": {"alpha": 0.5}}, "trained for config.alpha=0.1 but 0.5 was requested"),
    ],
)
def test_require_mismatch(saved: Path, require: dict[str, object], message: str) -> None:
    with pytest.raises(PolicyFileMismatch, match=message):
        load_policy(saved, require=require)


def test_matching_expectations_load(saved: Path) -> None:
    weights = (0.5, 0.25, 0.25)  # a tuple matches the stored JSON list
    policy = load_policy(saved, algorithm="moq", require={"weights": weights, "note": None})
    assert policy.meta["objectives"] == ["reach", "energy", "safety"]


def test_all_errors_share_the_base_class() -> None:
    for error in (PolicyFileNotFound, PolicyFileCorrupt, PolicyFileMismatch):
        assert issubclass(error, PolicyFileError)


# -- invalid arguments to save ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"algorithm": "q", "config": {"lr": [0.1, float("nan")]}}, r"meta\['config'\]\['lr'\]"),
        ({"algorithm": "q", "best": float("inf")}, "NaN/inf"),
        ({"algorithm": "q", "n": np.int64(3)}, "int64, which is not JSON-able"),
        ({"algorithm": "q", "tags": {"a", "b"}}, "set, which is not JSON-able"),
        ({"algorithm": "q", "raw": b"xy"}, "bytes, which is not JSON-able"),
        ({"algorithm": "q", "table": {1: "a"}}, "non-str key 1"),
        ({"config": {}}, "meta\\['algorithm'\\] must be a non-empty str"),
        ({"algorithm": ""}, "must be a non-empty str"),
        ({"algorithm": "q", "manifest": {}}, "reserved"),
        ({"algorithm": "q", "format_version": 2}, "reserved"),
    ],
)
def test_bad_meta_is_value_error(tmp_path: Path, meta: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        save_policy(tmp_path / "p", {"q": np.zeros(3)}, meta)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("arrays", "error", "message"),
    [
        ({"o": np.array([None, 1], dtype=object)}, ValueError, "dtype object"),
        ({"s": np.array(["a", "b"])}, ValueError, "only bool, integer, float and complex"),
        ({"r": np.zeros(2, dtype=[("x", "<f8")])}, ValueError, "only bool, integer"),
        ({"../escape": np.zeros(1)}, ValueError, "array name"),
        ({"": np.zeros(1)}, ValueError, "array name"),
        ({"a b": np.zeros(1)}, ValueError, "array name"),
        ({"list": [1.0, 2.0]}, TypeError, "not a numpy ndarray"),
    ],
)
def test_bad_arrays_are_rejected(
    tmp_path: Path, arrays: dict[str, Any], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        save_policy(tmp_path / "p", arrays, {"algorithm": "q"})
    assert list(tmp_path.iterdir()) == []


def test_saving_into_a_missing_directory_is_not_found(tmp_path: Path) -> None:
    target = tmp_path / "no" / "such" / "dir" / "p.policy"
    with pytest.raises(PolicyFileNotFound, match=r"directory .* does not exist"):
        save_policy(target, {}, {"algorithm": "q"})
    assert list(tmp_path.iterdir()) == []


# -- atomicity ----------------------------------------------------------------------------------


def old_and_new(tmp_path: Path) -> tuple[Path, bytes]:
    path = save_policy(tmp_path / "agent.policy", {"q": np.zeros((4, 2))}, {"algorithm": "old"})
    return path, path.read_bytes()


def assert_untouched(path: Path, old_bytes: bytes) -> None:
    assert path.read_bytes() == old_bytes
    assert load_policy(path).meta["algorithm"] == "old"
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left


def test_overwrite_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    path, _ = old_and_new(tmp_path)
    save_policy(path, {"q": np.ones((4, 2))}, {"algorithm": "new"})
    assert load_policy(path, algorithm="new").arrays["q"].sum() == 8.0
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


@pytest.mark.parametrize(
    ("target", "fault"),
    [
        ("os.replace", OSError(28, "No space left on device")),
        ("os.fsync", OSError(5, "Input/output error")),
        ("os.fsync", KeyboardInterrupt()),
    ],
)
def test_failed_write_leaves_the_old_file_intact(
    tmp_path: Path, target: str, fault: BaseException
) -> None:
    path, old_bytes = old_and_new(tmp_path)
    with mock.patch(target, side_effect=fault), pytest.raises(type(fault)):
        save_policy(path, {"q": np.ones((4, 2))}, {"algorithm": "new"})
    assert_untouched(path, old_bytes)


def test_failure_in_the_npy_writer_leaves_the_old_file_intact(tmp_path: Path) -> None:
    path, old_bytes = old_and_new(tmp_path)
    real_write = np.lib.format.write_array
    calls = []

    def fail_on_second_array(stream: Any, array: Any, **kwargs: Any) -> None:
        calls.append(array.shape)
        if len(calls) == 2:
            stream.write(b"\x93NUMPY half")
            raise MemoryError("simulated")
        real_write(stream, array, **kwargs)

    arrays = {"a": np.ones(3), "b": np.ones(5)}
    fault = mock.patch.object(np.lib.format, "write_array", side_effect=fail_on_second_array)
    with fault, pytest.raises(MemoryError):
        save_policy(path, arrays, {"algorithm": "new"})
    assert calls == [(3,), (5,)]
    assert_untouched(path, old_bytes)


CRASH_CHILD = """
import os, sys
from unittest import mock
import numpy as np
from control.policy_file import save_policy
with mock.patch("os.fsync", side_effect=lambda fd: os._exit(17)):
    save_policy(sys.argv[1], {"q": np.ones((64, 4))}, {"algorithm": "new"})
"""


def test_hard_crash_mid_save_never_leaves_a_partial_target(tmp_path: Path) -> None:
    path, old_bytes = old_and_new(tmp_path)
    root = str(Path(control.policy_file.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    child = subprocess.run(
        [sys.executable, "-c", CRASH_CHILD, str(path)], env=env, timeout=60, capture_output=True
    )
    assert child.returncode == 17, child.stderr.decode()
    assert path.read_bytes() == old_bytes
    assert load_policy(path).meta["algorithm"] == "old"
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p != path)
    assert len(leftovers) == 1 and leftovers[0].startswith(f".{path.name}.")
    assert leftovers[0].endswith(".tmp")  # the documented stale temporary, never at `path`
