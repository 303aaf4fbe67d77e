"""Real mosquitto brokers for the MQTT tests (the fixture lives in tests/fixtures/)."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))

from mosquitto import MosquittoBroker  # noqa: E402

USERS = {"helipad1": "vehicle-pw", "operator": "operator-pw", "observer": "observer-pw"}
DOCS_ACL = ROOT / "docs" / "mosquitto" / "acl"


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[MosquittoBroker]:
    """An anonymous broker on a free loopback port."""
    b = MosquittoBroker(tmp_path / "broker")
    b.start()
    try:
        yield b
    finally:
        b.stop()


@pytest.fixture
def secured_broker(tmp_path: Path) -> Iterator[MosquittoBroker]:
    """Passwords for helipad1 (the vehicle), operator and observer, and docs/mosquitto/acl."""
    b = MosquittoBroker(tmp_path / "secured", users=USERS, acl_file=DOCS_ACL)
    b.start()
    try:
        yield b
    finally:
        b.stop()
