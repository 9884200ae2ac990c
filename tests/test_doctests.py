"""Every docstring example in the package runs, and every public function has one."""

import doctest
import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import quatkit

_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _modules_with_examples() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(quatkit.__path__, "quatkit."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        if any(t.examples for t in doctest.DocTestFinder().find(mod)):
            names.append(info.name)
    return sorted(names)


MODULES = _modules_with_examples()


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, extraglobs={"np": np}, optionflags=_FLAGS, verbose=False)
    assert res.attempted > 0
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples in {name} failed"


def test_the_core_modules_are_among_them():
    for name in (
        "algebra",
        "rotation",
        "euler",
        "interpolate.elementwise",
        "interpolate.tracks",
        "interpolate.motion",
    ):
        assert f"quatkit.{name}" in MODULES


@pytest.mark.parametrize(
    "name", [n for n in quatkit.__all__ if inspect.isfunction(getattr(quatkit, n))]
)
def test_every_public_function_has_an_example(name):
    doc = inspect.getdoc(getattr(quatkit, name)) or ""
    assert "Examples" in doc and ">>>" in doc, f"quatkit.{name} has no Examples section"
