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

# The streaming-store probe times a kernel once per CPU and caches the answer for every
# later process: timed beside a test run's other workers its answer would be noise.
# Tests of streaming set quatkit._kernels._store.STREAM_WINS themselves.
os.environ.setdefault("QUATKIT_STREAM", "0")


# Lines a test records as ``record_property("summary", line)`` are printed at the end of
# the run; user properties travel from pytest-xdist workers to the main process.
_SUMMARIES: list[str] = []


def pytest_runtest_logreport(report):
    if report.when == "call":
        _SUMMARIES.extend(v for k, v in report.user_properties if k == "summary")


def pytest_terminal_summary(terminalreporter):
    for line in _SUMMARIES:
        terminalreporter.write_line(line)


@pytest.fixture(params=DTYPES, ids=["f64", "f32"])
def dtype(request):
    return request.param


@pytest.fixture(params=BATCH_SHAPES, ids=str)
def bshape(request):
    return request.param
