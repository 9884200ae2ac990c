"""Fixtures shared by the whole suite (helpers are in ``tests/helpers.py``)."""

import pytest

from tests.helpers import BATCH_SHAPES, DTYPES


@pytest.fixture(params=DTYPES, ids=["f64", "f32"])
def dtype(request):
    return request.param


@pytest.fixture(params=BATCH_SHAPES, ids=str)
def bshape(request):
    return request.param
