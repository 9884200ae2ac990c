"""quatkit: vectorised batches of 3-D rotations as plain ``(..., 4)`` NumPy arrays.

Components are (x, y, z, w), products are Hamilton's, rotations are active and
right-handed, Euler angles follow scipy's rules. Kernels are numba-compiled on first use
and cached; ``import quatkit`` compiles nothing.
"""

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as static tools see them; at run time they load on first use
    from .algebra import *  # noqa: F403
    from .align import *  # noqa: F403
    from .euler import *  # noqa: F403
    from .interpolate import *  # noqa: F403
    from .rotation import *  # noqa: F403

__version__ = "0.1.0"

# ``import quatkit`` loads neither NumPy nor numba: the command line (``quatkit --help``)
# and code that only needs a sub-package start fast. Each public name is imported from its
# family module on first access (PEP 562) and then kept in this module's namespace. Each
# tuple equals its module's ``__all__`` (tests/test_architecture.py checks it).
_EXPORTS = {
    "algebra": (
        "identity", "random", "multiply", "conjugate", "inverse", "norm", "normalize",
        "dot", "exp", "log", "power", "angle", "angle_between", "canonical", "is_unit",
        "mean", "approx_equal",
    ),
    "rotation": (
        "rotate", "from_axis_angle", "to_axis_angle", "from_rotvec", "to_rotvec",
        "from_matrix", "to_matrix", "from_two_vectors", "from_wxyz", "to_wxyz",
        "from_scipy", "to_scipy", "from_mrp", "to_mrp",
    ),
    "euler": ("from_euler", "to_euler", "GimbalLockWarning", "from_davenport", "to_davenport"),
    "align": ("align_vectors",),
    "interpolate": (
        "slerp", "nlerp", "squad", "squad_controls", "unflip", "sample_tracks",
        "angular_velocity", "integrate",
    ),
}  # fmt: skip
__all__ = [name for names in _EXPORTS.values() for name in names]
_LAZY = {name: mod for mod, names in _EXPORTS.items() for name in names}
# the public sub-modules, reachable as attributes (``quatkit.animation.bake``)
_SUBMODULES = frozenset(
    ("algebra", "rotation", "euler", "align", "interpolate", "kernels", "rigid", "scipy",
     "pointcloud", "animation", "dask", "bench", "cli")
)  # fmt: skip


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(__all__) | _SUBMODULES | {"__version__"})
