"""Fixtures of the conformance tests: one bus router per module, its children killed on the way out."""

from __future__ import annotations

import pytest

from tests.devices.conformance.processes import Bus


@pytest.fixture(scope="module")
def bus(tmp_path_factory):
    bus = Bus(tmp_path_factory.mktemp("conformance"))
    try:
        yield bus
    finally:
        bus.close()
