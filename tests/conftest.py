"""Fixtures shared by the whole suite (helpers are in ``tests/helpers.py``)."""

import os

import pytest
from hypothesis import settings

from tests.helpers import BATCH_SHAPES, DTYPES

# CI explores the same examples on every run (a failure there is reproducible, never a
# coin toss); local runs draw new ones each time and keep what they found.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(params=DTYPES, ids=["f64", "f32"])
def dtype(request):
    return request.param


@pytest.fixture(params=BATCH_SHAPES, ids=str)
def bshape(request):
    return request.param
