"""Timing, statistics, the correctness gate, JSON files and run-to-run comparison.

Statistics are taken over *rounds*; a round times ``number`` back-to-back calls with
``time.perf_counter`` and divides, so a call far shorter than the timer's resolution is
still measured. The first call is never timed (it is the warm-up and the correctness
check), at least 3 rounds are always taken, the median is the figure quoted, and a wide
spread (IQR above 20 % of the median) flags the measurement as noisy.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from .._files import atomic_open

__all__ = [
    "SCHEMA",
    "MIN_ROUNDS",
    "NOISY_IQR",
    "Stats",
    "summarize",
    "measure",
    "max_error",
    "gate_tolerance",
    "validate_doc",
    "write_json",
    "read_json",
    "compare",
    "Regression",
]

SCHEMA = "quatkit-bench/1"
MIN_ROUNDS = 3
NOISY_IQR = 0.20
# A round lasts at least this long, so timer resolution and loop overhead stay negligible.
ROUND_TARGET = 2e-3


@dataclass(frozen=True)
class Stats:
    """Per-call times in seconds over ``rounds`` rounds of ``number`` calls each."""

    min: float
    median: float
    q1: float
    q3: float
    iqr: float
    mean: float
    max: float
    rounds: int
    number: int
    noisy: bool

    def to_dict(self) -> dict:
        return asdict(self)


def summarize(times, number: int = 1) -> Stats:
    """Statistics of per-call times (one value per round).

    Parameters
    ----------
    times : sequence of float, length >= 3
        Per-call time of each round, seconds.
    number : int
        Calls per round (recorded only).

    Examples
    --------
    >>> s = summarize([1.0, 2.0, 3.0, 4.0, 100.0])
    >>> s.median, s.iqr, s.noisy
    (3.0, 2.0, True)
    """
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1 or t.size < MIN_ROUNDS:
        raise ValueError(
            f"Expected `times` to hold at least {MIN_ROUNDS} rounds, got {t.size}."
        )
    if not np.isfinite(t).all() or (t < 0).any():
        raise ValueError("Expected `times` to be finite and non-negative.")
    q1, med, q3 = (float(x) for x in np.percentile(t, [25, 50, 75]))
    iqr = q3 - q1
    return Stats(
        min=float(t.min()),
        median=med,
        q1=q1,
        q3=q3,
        iqr=iqr,
        mean=float(t.mean()),
        max=float(t.max()),
        rounds=int(t.size),
        number=int(number),
        noisy=bool(med > 0 and iqr > NOISY_IQR * med),
    )


def measure(
    fn: Callable[[], object],
    repeat: int = 5,
    min_time: float = 0.1,
    first: float | None = None,
    max_rounds: int = 1000,
    clock: Callable[[], float] = time.perf_counter,
) -> Stats:
    """Time ``fn()`` after it has been called once already (the caller's warm-up).

    Takes at least ``repeat`` (>= 3) rounds and keeps going until ``min_time`` seconds
    of timed calls have passed or ``max_rounds`` is reached. ``first`` is the duration
    of the warm-up call, used to size a round without another untimed call.
    """
    if repeat < MIN_ROUNDS:
        raise ValueError(f"Expected `repeat` to be at least {MIN_ROUNDS}, got {repeat}.")
    if first is None:
        t0 = clock()
        fn()
        first = clock() - t0
    number = 1
    if first < ROUND_TARGET:
        # size a round from a short probe: the warm-up call may have included compilation
        t0 = clock()
        fn()
        probe = max(clock() - t0, 1e-9)
        number = max(1, min(100_000, int(ROUND_TARGET / probe)))
    times: list[float] = []
    spent = 0.0
    while len(times) < repeat or (spent < min_time and len(times) < max_rounds):
        t0 = clock()
        for _ in range(number):
            fn()
        dt = clock() - t0
        spent += dt
        times.append(dt / number)
    return summarize(times, number)


def max_error(result: np.ndarray, reference: np.ndarray, quaternion: bool) -> float:
    """Largest absolute difference; quaternions are compared up to sign, row by row."""
    a = np.asarray(result, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        return math.inf
    if a.size == 0:
        return 0.0
    if quaternion:
        a2, b2 = a.reshape(-1, 4), b.reshape(-1, 4)
        d = np.minimum(np.abs(a2 - b2).max(axis=1), np.abs(a2 + b2).max(axis=1))
        err = float(d.max())
    else:
        err = float(np.abs(a - b).max())
    return err if math.isfinite(err) else math.inf


def gate_tolerance(dtype) -> float:
    """Absolute tolerance of the correctness gate (results are O(1) numbers).

    Looser than the unit tests' 1e-12 / 1e-6 because peers compute in their own way
    and the gate runs on large random batches; a wrong implementation is off by O(1).
    """
    return 1e-4 if np.dtype(dtype) == np.float32 else 1e-9


# ---------------------------------------------------------------- JSON documents

_STAT_KEYS = ("min", "median", "q1", "q3", "iqr", "rounds")
_STATUS = ("ok", "wrong", "skipped", "error")


def validate_doc(doc) -> dict:
    """Check that ``doc`` is a ``quatkit bench --json`` document; return it.

    Raises ``ValueError`` naming the first problem.
    """
    if not isinstance(doc, dict):
        raise ValueError("Expected a benchmark document (a JSON object).")
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"Expected schema {SCHEMA!r}, got {doc.get('schema')!r}.")
    for key in ("machine", "versions", "settings", "results"):
        if key not in doc:
            raise ValueError(f"Benchmark document lacks {key!r}.")
    for key in ("python", "cpu_count", "threading_layer", "threads", "bandwidth"):
        if key not in doc["machine"]:
            raise ValueError(f"Benchmark document's machine info lacks {key!r}.")
    if not isinstance(doc["results"], list):
        raise ValueError("Expected 'results' to be a list.")
    for i, r in enumerate(doc["results"]):
        for key in ("op", "lib", "n", "dtype", "status"):
            if key not in r:
                raise ValueError(f"Result {i} lacks {key!r}.")
        if r["status"] not in _STATUS:
            raise ValueError(f"Result {i} has unknown status {r['status']!r}.")
        if r["status"] == "ok":
            st = r.get("stats")
            if not isinstance(st, dict) or any(k not in st for k in _STAT_KEYS):
                raise ValueError(
                    f"Result {i} ({r['op']}, {r['lib']}) lacks statistics {_STAT_KEYS}."
                )
            if st["rounds"] < MIN_ROUNDS:
                raise ValueError(f"Result {i} has fewer than {MIN_ROUNDS} rounds.")
    return doc


def write_json(doc: dict, path) -> str:
    """Write ``doc`` to ``path`` atomically (:func:`quatkit._files.atomic_open`)."""
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with atomic_open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1, allow_nan=False)
        f.write("\n")
    return path


def read_json(path) -> dict:
    """Load and validate a benchmark document; ``ValueError`` if it is not one."""
    with open(path, encoding="utf-8") as f:
        try:
            doc = json.load(f)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} is not a benchmark JSON file: {exc}") from None
    try:
        return validate_doc(doc)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


# ---------------------------------------------------------------- comparison


@dataclass(frozen=True)
class Regression:
    op: str
    lib: str
    n: int
    dtype: str
    before: float
    after: float

    @property
    def ratio(self) -> float:
        return self.after / self.before

    def label(self) -> str:
        return f"{self.op}[{self.lib}, N={self.n}, {self.dtype}]"


def _key(r: dict) -> tuple:
    return (r["op"], r["lib"], int(r["n"]), r["dtype"])


def compare(current: dict, baseline: dict, libs=("quatkit",)) -> list[Regression]:
    """Every result timed in both documents, as (before, after) medians.

    Only rows of ``libs`` are returned (None: all libraries). Rows that are not "ok"
    in either document are left out.
    """
    base = {_key(r): r for r in baseline["results"] if r["status"] == "ok"}
    rows = []
    for r in current["results"]:
        if r["status"] != "ok" or (libs is not None and r["lib"] not in libs):
            continue
        b = base.get(_key(r))
        if b is None:
            continue
        rows.append(
            Regression(
                r["op"], r["lib"], int(r["n"]), r["dtype"],
                float(b["stats"]["median"]), float(r["stats"]["median"]),
            )
        )
    return rows


def regressions(rows: list[Regression], pct: float) -> list[Regression]:
    """Rows whose median grew by more than ``pct`` percent."""
    if not (pct >= 0 and math.isfinite(pct)):
        raise ValueError(f"Expected `--fail-if-slower` to be a non-negative percentage, got {pct}.")
    limit = 1.0 + pct / 100.0
    return [r for r in rows if r.before > 0 and r.ratio > limit]
