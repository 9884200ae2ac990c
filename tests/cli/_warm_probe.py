"""A stand-in warmup module for tests/cli/test_startup.py: one cached kernel, one
specialisation per dtype, compiled in well under a second."""

import numpy as np

from quatkit._kernels._jit import serial


@serial
def _probe_sum(x):
    s = x[0] * 0
    for i in range(x.shape[0]):
        s += x[i]
    return s


def _warmup(dtype, n):
    _probe_sum(np.ones(n, dtype))
