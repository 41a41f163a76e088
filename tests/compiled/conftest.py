"""Fixtures of the compiled path's tests."""

import warnings

import pytest


@pytest.fixture(autouse=True)
def _quiet():
    """The runs' LeadDwellWarning and the like are not what these tests look at."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield
