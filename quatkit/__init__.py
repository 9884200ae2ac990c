"""quatkit: vectorised batches of 3-D rotations as plain ``(..., 4)`` NumPy arrays.

Components are (x, y, z, w), products are Hamilton's, rotations are active and
right-handed, Euler angles follow scipy's rules. Kernels are numba-compiled on first use
and cached; ``import quatkit`` compiles nothing.
"""

from . import algebra, euler, interpolate, rotation
from .algebra import *  # noqa: F403
from .euler import *  # noqa: F403
from .interpolate import *  # noqa: F403
from .rotation import *  # noqa: F403

__version__ = "0.1.0"

# Each family module's ``__all__`` is the one list of its public names.
__all__ = [*algebra.__all__, *rotation.__all__, *euler.__all__, *interpolate.__all__]

# The public sub-modules, importable as ``quatkit.<name>``.
_SUBMODULES = (
    "algebra",
    "rotation",
    "euler",
    "interpolate",
    "kernels",
    "pointcloud",
    "animation",
    "dask",
    "bench",
    "cli",
)


def __dir__() -> list[str]:
    return sorted(set(__all__) | set(_SUBMODULES) | {"__version__"})
