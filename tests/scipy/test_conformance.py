"""scipy's own test suite, as installed with scipy, run against :mod:`quatkit.scipy`.

The test modules of ``scipy.spatial.transform`` are run in a subprocess with
``tests/scipy/scipy_conformance_plugin.py``, which replaces scipy's classes by quatkit's before
collection. Asserted here: the collected modules hold quatkit's classes; at least 97% of
the tests that run pass; the failures are exactly those listed, with a reason each, in
``tests/scipy/conformance_failures.txt`` (only tests of scipy's internals belong there).
Nothing of scipy's is copied into this repository.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

scipy = pytest.importorskip("scipy")
import quatkit.scipy as qs  # noqa: E402

# The failure list is written against this scipy release's test modules.
SCIPY_SERIES = "1.17."
if not scipy.__version__.startswith(SCIPY_SERIES):
    pytest.skip(
        f"the conformance list is for scipy {SCIPY_SERIES}x, scipy {scipy.__version__} "
        "is installed",
        allow_module_level=True,
    )

HERE = Path(__file__).resolve().parent
LIST = HERE / "conformance_failures.txt"
# test module -> the quatkit class it needs (the module runs once that class exists)
MODULES = {
    "test_rotation": "Rotation",
    "test_rotation_groups": "Rotation",
    "test_rotation_spline": "RotationSpline",
    "test_rigid_transform": "RigidTransform",
}
MIN_PASS = 0.97
# one worker runs this module: its fixture runs scipy's suite once per process
pytestmark = pytest.mark.xdist_group("conformance")


def read_list(path: Path = LIST) -> dict[str, str]:
    """``test id -> reason`` from the failure list (``id  # reason`` per line)."""
    listed = {}
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        nodeid, sep, reason = line.partition("#")
        if not sep or not reason.strip():
            raise ValueError(f"{path.name}: entry without a reason: {line!r}")
        listed[nodeid.strip()] = reason.strip()
    return listed


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tests_dir = Path(scipy.__file__).resolve().parent / "spatial" / "transform" / "tests"
    assert tests_dir.is_dir(), tests_dir
    present = [m for m, cls in MODULES.items() if hasattr(qs, cls)]
    tmp = tmp_path_factory.mktemp("conformance")
    report = tmp / "report.json"
    env = dict(os.environ)
    env["QUATKIT_CONFORMANCE_REPORT"] = str(report)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    env.pop("SCIPY_ARRAY_API", None)  # NumPy inputs only
    cmd = [
        sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
        "-p", "no:randomly",  # scipy's order and seeds, if pytest-randomly is installed
        "-p", "scipy_conformance_plugin", "-W", "ignore::DeprecationWarning",
        f"--rootdir={Path(scipy.__file__).resolve().parent.parent}",
        "--pyargs", *[f"scipy.spatial.transform.tests.{m}" for m in present],
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
    assert report.exists(), proc.stdout[-3000:] + proc.stderr[-3000:]
    data = json.loads(report.read_text())
    data["present"] = present
    data["tail"] = proc.stdout[-2000:]
    return data


def test_collected_modules_hold_quatkit_classes(run):
    mods = run["modules"]
    assert {m.rsplit(".", 1)[-1] for m in mods} == set(run["present"])
    for name, checks in mods.items():
        assert checks, f"{name} holds none of the swapped classes"
        bad = [cls for cls, ok in checks.items() if not ok]
        assert not bad, f"{name} still holds scipy's {bad}"


def test_failures_are_exactly_the_listed_ones(run, record_property):
    outcomes = run["outcomes"]
    failed = {k for k, v in outcomes.items() if v == "failed"}
    passed = {k for k, v in outcomes.items() if v == "passed"}
    skipped = {k for k, v in outcomes.items() if v == "skipped"}
    present = tuple(f"{m}.py::" for m in run["present"])
    listed = {k: r for k, r in read_list().items() if k.startswith(present)}
    ran = len(failed) + len(passed)
    # the counts show at the end of every run (tests/conftest.py), on workers too
    record_property(
        "summary",
        f"scipy conformance: {len(outcomes)} collected, {len(passed)} passed, "
        f"{len(failed)} failed ({len(listed)} listed), {len(skipped)} skipped; "
        f"modules: {', '.join(run['present'])}",
    )
    assert ran > 0
    new = sorted(failed - set(listed))
    fixed = sorted(set(listed) & passed)
    gone = sorted(set(listed) - set(outcomes))
    assert not new, f"{len(new)} failing test(s) not on the list:\n" + "\n".join(new)
    assert not fixed, (
        f"{len(fixed)} listed test(s) now pass; remove them from {LIST.name}:\n" + "\n".join(fixed)
    )
    assert not gone, "listed test(s) not collected:\n" + "\n".join(gone)
    assert len(passed) / ran >= MIN_PASS, f"{len(passed)}/{ran} passed"


def test_every_class_is_provided():
    missing = [cls for cls in sorted(set(MODULES.values())) if not hasattr(qs, cls)]
    assert not missing, f"quatkit.scipy does not provide {missing} yet"


def test_failure_list_entries_have_reasons(tmp_path):
    bad = tmp_path / "list.txt"
    bad.write_text("test_rotation.py::test_x[numpy]\n")
    with pytest.raises(ValueError, match="without a reason"):
        read_list(bad)
    assert all(read_list().values())
