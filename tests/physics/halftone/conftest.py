"""Fixtures of the halftone tests: the CMYK and the 44-ink library simulators."""

from __future__ import annotations

import pytest

from nsmlib.physics import halftone as ht


@pytest.fixture(scope="module")
def cmyk():
    return ht.cmyk_simulator()


@pytest.fixture(scope="module")
def library():
    return ht.library_simulator()
