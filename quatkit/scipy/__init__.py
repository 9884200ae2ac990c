"""scipy-compatible rotations on quatkit's kernels: a one-line switch.

.. code-block:: python

    from quatkit.scipy import Rotation, Slerp, RotationSpline, RigidTransform
    # was: from scipy.spatial.transform import Rotation, Slerp, RotationSpline, RigidTransform

The classes copy the API and the semantics of scipy 1.17's ``scipy.spatial.transform``
for NumPy inputs (scipy's own test suite is run against them:
``tests/scipy/test_conformance.py``), and run their batch methods through quatkit's numba
kernels. They follow scipy where it differs from quatkit's functional API: float64 only,
NaN propagates through conversions instead of being refused, scipy's exception types and
messages. Objects of this module and of scipy do not mix: ``quatkit_rotation *
scipy_rotation`` is a ``TypeError``; convert with ``Rotation.from_scipy(r)`` /
``r.to_scipy()`` (or :func:`quatkit.from_scipy` / :func:`quatkit.to_scipy`, which accept
both kinds).

Taken from scipy rather than reimplemented (rare, non-batch): ``Rotation.create_group``
(scipy's tables of the finite groups, built through this class) and the handling of the
``rng`` / ``random_state`` argument of ``Rotation.random`` (so that a seed gives the same
rotations as scipy). ``Rotation.reduce`` is computed with NumPy. Everything else runs
through quatkit's kernels.
"""

from __future__ import annotations

from ._rigid import RigidTransform as RigidTransform
from ._rotation import Rotation as Rotation
from ._slerp import Slerp as Slerp
from ._spline import RotationSpline as RotationSpline

__all__ = ["Rotation", "Slerp", "RotationSpline", "RigidTransform"]
