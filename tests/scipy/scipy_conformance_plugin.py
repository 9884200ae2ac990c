"""pytest plugin for the scipy conformance run (loaded with ``-p`` in a subprocess by
``tests/scipy/test_conformance.py``; not collected as a test module).

At import, before any test module is collected, it puts quatkit's classes in the place
of scipy's in ``scipy.spatial.transform``, so scipy's own test modules, which import
``Rotation``, ``Slerp``, ``RotationSpline`` and ``RigidTransform`` from there, test
quatkit's. It writes a JSON report to ``$QUATKIT_CONFORMANCE_REPORT``: every test's
outcome and, for each collected module, whether its globals hold quatkit's classes.
"""

from __future__ import annotations

import json
import os

import scipy.spatial.transform as _sst

import quatkit.scipy as _qs

NAMES = ("Rotation", "Slerp", "RotationSpline", "RigidTransform")
SWAPPED = tuple(n for n in NAMES if hasattr(_qs, n))


def _share_capabilities(ours, theirs) -> None:
    """scipy's test modules look up each method they test in scipy's array-API
    capabilities table (test metadata: which backends to skip); give quatkit's methods
    the entries of scipy's methods of the same name."""
    from scipy._lib._array_api import xp_capabilities_table as table

    for name in dir(theirs):
        try:
            key = getattr(theirs, name)
            cap = table[key]
        except (KeyError, TypeError, AttributeError):
            continue
        if hasattr(ours, name):
            table[getattr(ours, name)] = cap


for _n in SWAPPED:
    _share_capabilities(getattr(_qs, _n), getattr(_sst, _n))
    setattr(_sst, _n, getattr(_qs, _n))

_outcomes: dict[str, str] = {}
_modules: dict[str, dict[str, bool]] = {}


def _key(nodeid: str) -> str:
    path, _, rest = nodeid.partition("::")
    return os.path.basename(path) + "::" + rest


def pytest_collection_finish(session):
    for item in session.items:
        mod = getattr(item, "module", None)
        if mod is None or mod.__name__ in _modules:
            continue
        _modules[mod.__name__] = {
            n: getattr(mod, n) is getattr(_qs, n) for n in SWAPPED if n in vars(mod)
        }


def pytest_runtest_logreport(report):
    key = _key(report.nodeid)
    if report.when == "call" or report.outcome != "passed":
        if report.outcome == "failed" or key not in _outcomes or report.when == "call":
            if _outcomes.get(key) != "failed":
                _outcomes[key] = report.outcome


def pytest_sessionfinish(session, exitstatus):
    path = os.environ.get("QUATKIT_CONFORMANCE_REPORT")
    if not path:
        return
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump({"swapped": SWAPPED, "modules": _modules, "outcomes": _outcomes}, fh)
    os.replace(tmp, path)
