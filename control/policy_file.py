"""Save and load a trained agent as one self-checking file: named numpy arrays plus metadata.

Format "helipad-policy" v1 is a zip archive (members DEFLATEd, dated 1980-01-01, so equal
inputs give byte-identical files) holding, in order:

- ``meta.json``: a JSON object, keys sorted: the caller's metadata (``algorithm`` required;
  typically ``config``, ``world``, ``objectives``, ``weights``, any timestamps) plus four
  reserved keys: ``format`` ("helipad-policy"), ``format_version`` (1), ``helipad_version``
  (or "unknown") and ``manifest``: ``{name: {"dtype": "<f8", "shape": [4, 2], "sha256": h}}``
  where ``h`` is the hex sha256 of the array's whole ``.npy`` member.
- ``arrays/<name>.npy`` per manifest entry, in name order, numpy ``.npy`` format (header
  1.0/2.0); bool, integer, float and complex dtypes only; nothing is ever pickled.

The zip comment, i.e. the file's last 86 bytes, is ``helipad-policy sha256:`` and the hex
sha256 of every byte before that hex digest, so any truncation or changed byte is caught.
Loading checks that trailer, the zip CRCs, that the members are exactly meta.json plus the
manifest's arrays, each array's sha256, and each ``.npy`` header against the manifest.
Arrays load read-only (``.copy()`` one to train it further). Errors (``.path`` is the file,
``.problem`` the reason)::

    PolicyFileError
    ├── PolicyFileNotFound   load: no such file; save: the target directory is missing
    ├── PolicyFileCorrupt    not a policy file, truncated, checksum failure, malformed
    └── PolicyFileMismatch   valid, but wrong for the caller (``algorithm``, a ``require``
                             key, a newer format_version); has .key, .expected, .actual

Bad arguments to :func:`save_policy` (non-JSON or NaN/inf meta, object arrays) raise
ValueError/TypeError; other OS failures propagate as OSError. Saving is atomic: a temporary
``.<name>.<random>.tmp`` beside the target is written, fsynced, ``os.replace``d onto the
target and the directory fsynced; on an exception it is removed and an existing target is
untouched. A hard crash can leave only that stale temporary, never a partial target.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import io
import json
import math
import os
import re
import secrets
import struct
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "PolicyFile",
    "PolicyFileCorrupt",
    "PolicyFileError",
    "PolicyFileMismatch",
    "PolicyFileNotFound",
    "load_policy",
    "save_policy",
]

FORMAT = "helipad-policy"
FORMAT_VERSION = 1

_META = "meta.json"
_RESERVED = frozenset({"format", "format_version", "helipad_version", "manifest"})
_SEGMENT = r"[A-Za-z0-9_][A-Za-z0-9_.-]*"
_NAME = re.compile(rf"{_SEGMENT}(/{_SEGMENT})*")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_KINDS = "biufc"  # bool, signed, unsigned, float, complex
_EPOCH = (1980, 1, 1, 0, 0, 0)
_TRAILER = b"helipad-policy sha256:"  # + 64 hex digits: the zip comment, last in the file
# What zipfile, zlib, json and numpy's .npy header parser raise on damaged bytes.
_ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, struct.error, EOFError, RuntimeError)
_DECODE_ERRORS = (*_ZIP_ERRORS, ValueError, LookupError, ArithmeticError)

Array = npt.NDArray[Any]


class PolicyFileError(Exception):
    """A policy file could not be loaded or saved; the message names the file."""

    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem


class PolicyFileNotFound(PolicyFileError):
    """No policy file at the path (load), or no directory to save it in (save)."""


class PolicyFileCorrupt(PolicyFileError):
    """Not a policy file, or a damaged one: truncated, checksum failure, malformed."""


class PolicyFileMismatch(PolicyFileError):
    """A valid policy file whose content is not what the caller asked for."""

    def __init__(
        self, path: Path, problem: str, *, key: str, expected: object, actual: object
    ) -> None:
        super().__init__(path, problem)
        self.key = key
        self.expected = expected
        self.actual = actual


@dataclass(frozen=True)
class PolicyFile:
    """A loaded policy: read-only arrays by name, and the whole of meta.json."""

    arrays: dict[str, Array]
    meta: dict[str, Any]


def save_policy(
    path: str | os.PathLike[str],
    arrays: Mapping[str, Array | np.generic[Any]],
    meta: Mapping[str, object],
) -> Path:
    """Atomically write ``arrays`` and ``meta`` to ``path`` (see the module docstring)."""
    target = Path(path)
    members: list[tuple[str, bytes]] = []
    manifest: dict[str, object] = {}
    for name in sorted(arrays):
        blob, manifest[name] = _encode_array(name, arrays[name])
        members.append((_member(name), blob))
    members.insert(0, (_META, _encode_meta(meta, manifest)))
    _write_atomic(target, _encode_file(members))
    return target


def load_policy(
    path: str | os.PathLike[str],
    *,
    algorithm: str | None = None,
    require: Mapping[str, object] | None = None,
) -> PolicyFile:
    """Read and verify a policy file, then check what the caller expects of it.

    ``algorithm`` must equal ``meta["algorithm"]``, and each ``require`` value must equal the
    file's value for that key once made plain JSON (tuples compare as lists); the first
    difference, by dotted path for nested dicts, is named in the PolicyFileMismatch.
    """
    source = Path(path)
    data = _read_checked(source)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            meta = _read_meta(source, archive)
            arrays = {n: _read_array(source, archive, n, e) for n, e in meta["manifest"].items()}
    except _DECODE_ERRORS as err:
        problem = f"damaged or truncated ({type(err).__name__}: {err}); re-save or retrain it"
        raise PolicyFileCorrupt(source, problem) from err
    expected = {} if algorithm is None else {"algorithm": algorithm}
    for key, wanted in {**expected, **(require or {})}.items():
        _check_expected(source, meta, key, wanted)
    return PolicyFile(arrays=arrays, meta=meta)


def _helipad_version() -> str:
    try:
        return importlib.metadata.version("helipad-gcs")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _member(name: str) -> str:
    return f"arrays/{name}.npy"


def _encode_array(name: object, array: object) -> tuple[bytes, dict[str, object]]:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"array name {name!r} must be letters, digits, '_', '.', '-' and '/'")
    if not isinstance(array, np.ndarray | np.generic):
        raise TypeError(f"array {name!r} is a {type(array).__name__}, not a numpy ndarray")
    array = np.asarray(array)
    if array.dtype.kind not in _KINDS:
        raise ValueError(
            f"array {name!r} has dtype {array.dtype}; only bool, integer, float and complex "
            "arrays can be saved (no pickle) - put other data in meta"
        )
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    blob = buffer.getvalue()
    digest = hashlib.sha256(blob).hexdigest()
    return blob, {"dtype": array.dtype.str, "shape": list(array.shape), "sha256": digest}


def _encode_meta(meta: Mapping[str, object], manifest: dict[str, object]) -> bytes:
    if not isinstance(meta, Mapping):
        raise TypeError(f"meta must be a mapping, not {type(meta).__name__}")
    algorithm = meta.get("algorithm")
    if not isinstance(algorithm, str) or not algorithm:
        raise ValueError("meta['algorithm'] must be a non-empty str naming the algorithm")
    if clash := sorted(str(key) for key in _RESERVED.intersection(meta)):
        raise ValueError(f"meta keys {clash} are reserved for save_policy; rename them")
    document = _to_json(meta, "meta")
    assert isinstance(document, dict)
    document |= {"format": FORMAT, "format_version": FORMAT_VERSION, "manifest": manifest}
    document["helipad_version"] = _helipad_version()
    return (json.dumps(document, sort_keys=True, indent=2, allow_nan=False) + "\n").encode()


def _to_json(value: object, where: str) -> object:
    """A plain-JSON copy of ``value`` (tuples become lists), or a ValueError naming ``where``."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{where} is {value}; JSON has no NaN/inf, use a finite number")
        return value
    if isinstance(value, list | tuple):
        return [_to_json(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, Mapping):
        plain: dict[str, object] = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"{where} has non-str key {key!r}; JSON keys must be str")
            plain[key] = _to_json(item, f"{where}[{key!r}]")
        return plain
    raise ValueError(
        f"{where} is a {type(value).__name__}, which is not JSON-able; "
        "convert it (e.g. .item(), .tolist(), str())"
    )


def _encode_file(members: list[tuple[str, bytes]]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, blob in members:
            info = zipfile.ZipInfo(name, date_time=_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, blob)
        archive.comment = _TRAILER + b"0" * 64
    body = buffer.getvalue()[:-64]
    return body + hashlib.sha256(body).hexdigest().encode()


def _write_atomic(target: Path, data: bytes) -> None:
    directory = target.parent
    if not directory.is_dir():
        raise PolicyFileNotFound(target, f"cannot save: directory '{directory}' does not exist")
    temporary = directory / f".{target.name}.{secrets.token_hex(6)}.tmp"
    try:
        with open(temporary, "xb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    if os.name == "posix":
        descriptor = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)


def _read_checked(source: Path) -> bytes:
    """The file's bytes, once its zip signature and whole-file checksum trailer are verified."""
    try:
        data = source.read_bytes()
    except FileNotFoundError:
        raise PolicyFileNotFound(source, "no such policy file; train one or fix the path") from None
    if not data.startswith(b"PK\x03\x04"):
        found = "an empty file" if not data else f"data starting {data[:8]!r}"
        raise PolicyFileCorrupt(source, f"not a helipad policy file (found {found}, not a zip)")
    if data[-64 - len(_TRAILER) : -64] != _TRAILER:
        raise PolicyFileCorrupt(source, "truncated, or not a helipad policy (no checksum trailer)")
    if hashlib.sha256(data[:-64]).hexdigest().encode() != data[-64:]:
        raise PolicyFileCorrupt(source, "file checksum mismatch: damaged; re-save or retrain it")
    return data


def _reject_constant(name: str) -> object:
    raise ValueError(f"meta.json contains {name}")


def _read_meta(source: Path, archive: zipfile.ZipFile) -> dict[str, Any]:
    names = archive.namelist()
    if _META not in names:
        raise PolicyFileCorrupt(source, "zip archive without meta.json; not a helipad policy")
    meta = json.loads(archive.read(_META), parse_constant=_reject_constant)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise PolicyFileCorrupt(source, f"meta.json lacks format {FORMAT!r}; not a policy file")
    version = meta.get("format_version")
    if type(version) is not int or version < 1:
        raise PolicyFileCorrupt(source, f"meta.json has invalid format_version {version!r}")
    if version > FORMAT_VERSION:
        problem = (
            f"format_version {version} (written by helipad-gcs {meta.get('helipad_version')}) "
            f"is newer than this helipad-gcs reads ({FORMAT_VERSION}); upgrade helipad-gcs"
        )
        raise PolicyFileMismatch(
            source, problem, key="format_version", expected=FORMAT_VERSION, actual=version
        )
    if not isinstance(meta.get("algorithm"), str):
        raise PolicyFileCorrupt(source, "meta.json has no 'algorithm' string")
    manifest = meta.get("manifest")
    if not isinstance(manifest, dict) or not all(_valid_entry(k, e) for k, e in manifest.items()):
        raise PolicyFileCorrupt(source, "meta.json has a malformed array manifest")
    expected = {_META, *map(_member, manifest)}
    if len(names) != len(set(names)) or not set(names) <= expected:
        raise PolicyFileCorrupt(source, "archive has duplicate or unlisted members")
    for name in manifest:
        if _member(name) not in names:
            raise PolicyFileCorrupt(source, f"array {name!r} listed in meta.json is missing")
    return meta


def _valid_entry(name: str, entry: object) -> bool:
    return (
        _NAME.fullmatch(name) is not None
        and isinstance(entry, dict)
        and isinstance(entry.get("dtype"), str)
        and isinstance(entry.get("sha256"), str)
        and _SHA256.fullmatch(entry["sha256"]) is not None
        and isinstance(shape := entry.get("shape"), list)
        and all(type(n) is int and n >= 0 for n in shape)
    )


def _read_array(source: Path, archive: zipfile.ZipFile, name: str, entry: dict[str, Any]) -> Array:
    blob = archive.read(_member(name))
    if hashlib.sha256(blob).hexdigest() != entry["sha256"]:
        raise PolicyFileCorrupt(source, f"array {name!r} fails its sha256 check; file is damaged")
    stream = io.BytesIO(blob)
    major, _ = np.lib.format.read_magic(stream)
    if major not in (1, 2):
        raise PolicyFileCorrupt(source, f"array {name!r} has unsupported .npy version {major}")
    reader = (
        np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
    )
    shape, fortran_order, dtype = reader(stream)
    payload = memoryview(blob)[stream.tell() :]
    count = math.prod(shape)
    if (
        dtype.kind not in _KINDS
        or dtype.str != entry["dtype"]
        or list(shape) != entry["shape"]
        or len(payload) != count * dtype.itemsize
    ):
        raise PolicyFileCorrupt(source, f"array {name!r} does not match its manifest entry")
    flat = np.frombuffer(payload, dtype=dtype, count=count)
    return flat.reshape(shape, order="F" if fortran_order else "C")


def _check_expected(source: Path, meta: dict[str, Any], key: str, wanted: object) -> None:
    want = _to_json(wanted, f"require[{key!r}]")
    if key not in meta:
        problem = f"metadata has no {key!r}, but {key}={_show(want)} was required; retrain it"
        raise PolicyFileMismatch(source, problem, key=key, expected=want, actual=None)
    difference = _difference(meta[key], want, key)
    if difference is not None:
        where, have, need = difference
        problem = (
            f"policy was trained for {where}={_show(have)} but {_show(need)} was requested; "
            f"retrain it, or load a policy trained for that {key}"
        )
        raise PolicyFileMismatch(source, problem, key=key, expected=want, actual=meta[key])


_ABSENT = object()


def _difference(have: object, want: object, where: str) -> tuple[str, object, object] | None:
    """The first (dotted path, file value, wanted value) where two JSON values differ."""
    if isinstance(have, dict) and isinstance(want, dict):
        for key in sorted(set(have) | set(want)):
            found = _difference(have.get(key, _ABSENT), want.get(key, _ABSENT), f"{where}.{key}")
            if found is not None:
                return found
        return None
    return None if have == want else (where, have, want)


def _show(value: object) -> str:
    text = "(absent)" if value is _ABSENT else json.dumps(value, sort_keys=True)
    return text if len(text) <= 80 else text[:77] + "..."
