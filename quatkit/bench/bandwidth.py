"""Memory bandwidth of this machine, measured with numba-parallel STREAM-style loops.

``copy`` (b = a) moves 2 arrays per element, ``triad`` (a = b + s c) moves 3; bytes are
counted once per array touched (write-allocate traffic is not counted, as STREAM does).
The arrays are far larger than any cache, so the figure is main-memory bandwidth. An
op that must read ``r`` and write ``w`` bytes can then not finish faster than
``(r + w) / bandwidth``: that is the lower bound "× bound" is measured against.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import numpy as np

from .._dispatch import variant
from .._kernels import bench as _k
from .harness import measure

__all__ = ["Bandwidth", "measure_bandwidth", "last_level_cache"]


@dataclass(frozen=True)
class Bandwidth:
    """Medians in bytes per second; ``best`` is the larger of the two."""

    copy: float
    triad: float
    array_bytes: int
    threads: int
    copy_iqr: float
    triad_iqr: float

    @property
    def best(self) -> float:
        return max(self.copy, self.triad)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["best"] = self.best
        return d


def measure_bandwidth(mib: int = 128, repeat: int = 5) -> Bandwidth:
    """Median copy and triad bandwidth over ``repeat`` passes on arrays of ``mib`` MiB.

    Examples
    --------
    >>> bw = measure_bandwidth(mib=8, repeat=3)
    >>> bw.best > 0
    True
    """
    import numba

    if mib < 1:
        raise ValueError(f"Expected `mib` to be at least 1, got {mib}.")
    n = mib * (1 << 20) // 8
    a = np.empty(n)
    b = np.empty(n)
    c = np.empty(n)
    # threaded (n is large), with every thread whatever else runs at this moment
    copy, triad = variant(_k.copy, n, share=False), variant(_k.triad, n, share=False)
    # untimed passes: compile (or load) the kernels and fault every page in
    a.fill(1.0)
    c.fill(2.0)
    copy(a, b)
    triad(a, b, c, 3.0)
    sc = measure(lambda: copy(a, b), repeat=repeat, min_time=0.0)
    st = measure(lambda: triad(a, b, c, 3.0), repeat=repeat, min_time=0.0)
    nb = n * 8
    return Bandwidth(
        copy=2 * nb / sc.median,
        triad=3 * nb / st.median,
        array_bytes=nb,
        threads=numba.get_num_threads(),
        copy_iqr=sc.iqr / sc.median,
        triad_iqr=st.iqr / st.median,
    )


def last_level_cache() -> int | None:
    """Size in bytes of the largest CPU cache (Linux sysfs), or None if unknown."""
    base = "/sys/devices/system/cpu/cpu0/cache"
    best = None
    try:
        entries = os.listdir(base)
    except OSError:
        return None
    for e in entries:
        if not e.startswith("index"):
            continue
        try:
            with open(os.path.join(base, e, "size")) as f:
                text = f.read().strip()
        except OSError:
            continue
        mult = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}.get(text[-1:], 1)
        digits = text[:-1] if text[-1:] in "KMG" else text
        if digits.isdigit():
            size = int(digits) * mult
            best = size if best is None else max(best, size)
    return best
