"""The exp, log and power kernels are their own flat twins: a full C-contiguous batch
runs the flat form (the loops vectorise), any other view the 2-D form; both give the
same bits, in both dtypes, with and without broadcasting."""

from __future__ import annotations

import numpy as np
import pytest

import quatkit as qk
from quatkit._kernels import algebra as K


def _batch(dtype, n=3000):
    rng = np.random.default_rng(17)
    q = rng.standard_normal((n, 4)) * np.exp(rng.uniform(-4.0, 4.0, (n, 1)))
    q[::37, :3] = 0.0  # real quaternions, both signs of w
    q[::74, 3] *= -1.0
    q[5::41, :3] = 1e-170  # a vector part whose squares underflow
    return q.astype(dtype), rng.uniform(-2.5, 2.5, n).astype(dtype)


def _strided(a):
    """The same values as a view that is not C-contiguous (the 2-D form runs)."""
    wide = np.zeros((a.shape[0], 2 * a.shape[1]) if a.ndim == 2 else 2 * a.shape[0], a.dtype)
    view = wide[:, ::2] if a.ndim == 2 else wide[::2]
    view[...] = a
    assert not view.flags.c_contiguous
    return view


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("op", ["exp", "log", "power", "power one t", "power one q"])
def test_flat_and_2d_forms_give_the_same_bits(op, dtype):
    q, t = _batch(dtype)
    if op == "exp":
        q = q / np.float32(8.0)  # arguments of exp within range
        flat, rows = qk.exp(q), qk.exp(_strided(q))
    elif op == "log":
        flat, rows = qk.log(q), qk.log(_strided(q))
    elif op == "power":
        flat, rows = qk.power(q, t), qk.power(_strided(q), _strided(t))
    elif op == "power one t":  # a broadcast operand: the 2-D form, against the full batch
        flat, rows = qk.power(q, np.repeat(t[:1], t.size)), qk.power(q, t[:1])
    else:
        flat, rows = qk.power(np.repeat(q[:1], t.size, 0), t), qk.power(q[:1], t)
    assert flat.dtype == rows.dtype == dtype
    assert np.array_equal(flat.view(np.uint8), rows.view(np.uint8))


def test_the_kernels_are_registered_as_their_own_flat_twins():
    for k in (K.exp, K.log, K.power):
        assert k.flat is not None and k.flat.kernel is k and not k.flat.streams
    q, t = _batch(np.float64, 200)
    qk.power(q, t)
    assert any(s[0].ndim == 1 for s in K.power.serial.signatures)
