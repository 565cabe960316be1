"""Shared test settings.

``PENRISK_TEST_SIZE`` is the size knob: ``small`` (default, what CI runs) keeps every
heavy check short; ``full`` runs them at full size (finer steps, more samples).
"""

import os

import pytest

SIZE = os.environ.get("PENRISK_TEST_SIZE", "small")
if SIZE not in ("small", "full"):
    raise ValueError(f"PENRISK_TEST_SIZE={SIZE!r}: use 'small' or 'full'")
FULL = SIZE == "full"


def pytest_report_header(config):
    return f"penrisk test size: {SIZE} (PENRISK_TEST_SIZE=small|full)"


@pytest.fixture(scope="session")
def full_size():
    return FULL
