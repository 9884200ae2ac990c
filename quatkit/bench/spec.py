"""What an operation of ``quatkit bench`` is (:class:`Op`) and one library's way of
running it (:class:`Impl`): the vocabulary :mod:`quatkit.bench.ops` and
:mod:`quatkit.bench.peers` share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SEQ", "Impl", "Op", "same"]

# The Euler sequence every library is timed on.
SEQ = "xyz"


def same(x):
    return x


@dataclass
class Impl:
    """One library's way of doing an op: ``run(*prepare(*inputs))``."""

    run: Callable
    prepare: Callable | None = None
    output: Callable = same
    float64_only: bool = False
    note: str = ""


@dataclass
class Op:
    """An operation, its inputs and the memory traffic it needs.

    ``io`` is (floats read, floats written) per element, counted once each as STREAM
    does; with the measured bandwidth it gives the op's lower-bound time. ``compare``
    says how results are checked: ``"quat"`` up to sign, ``"rotvec"`` as the rotation
    they name, ``"array"`` entry by entry.
    """

    name: str
    title: str
    make: Callable[[int, np.dtype], tuple]
    io: tuple[int, int]
    compare: str = "array"
    memory_bound: bool = True
    total: bool = False
    impls: dict[str, Impl] = field(default_factory=dict)
    elements: Callable[[int], int] = same

    def bytes(self, n: int, dtype) -> int:
        return (self.io[0] + self.io[1]) * np.dtype(dtype).itemsize * self.elements(n)
