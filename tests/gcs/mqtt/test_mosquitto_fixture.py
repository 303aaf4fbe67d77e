"""The broker fixture itself: restart on the same port, and a clear failure without mosquitto."""

from __future__ import annotations

import socket
from pathlib import Path
from unittest import mock

import pytest
from mosquitto import INSTALL_HINT, MosquittoBroker, find_mosquitto


def test_restart_comes_back_on_the_same_port(broker: MosquittoBroker) -> None:
    port, first_pid = broker.port, broker.pid
    broker.restart()
    assert broker.port == port and broker.pid != first_pid and broker.running
    with socket.create_connection((broker.host, port), timeout=1.0):
        pass
    broker.kill()
    assert not broker.running
    with pytest.raises(OSError):
        socket.create_connection((broker.host, port), timeout=1.0).close()


def test_missing_mosquitto_fails_with_the_install_command(tmp_path: Path) -> None:
    with (
        mock.patch("shutil.which", return_value=None),
        mock.patch.object(Path, "exists", return_value=False),
        pytest.raises(pytest.fail.Exception, match="apt-get install -y mosquitto"),
    ):
        find_mosquitto()
    assert INSTALL_HINT == "mosquitto is not installed: apt-get install -y mosquitto"
