"""quatkit: vectorised batches of 3-D rotations as plain ``(..., 4)`` NumPy arrays.

Components are (x, y, z, w), products are Hamilton's, rotations are active and
right-handed, Euler angles follow scipy's rules. Kernels are numba-compiled on first use
and cached; ``import quatkit`` compiles nothing.
"""

from __future__ import annotations

from ._algebra import angle as angle
from ._algebra import angle_between as angle_between
from ._algebra import canonical as canonical
from ._algebra import conjugate as conjugate
from ._algebra import dot as dot
from ._algebra import exp as exp
from ._algebra import identity as identity
from ._algebra import inverse as inverse
from ._algebra import is_unit as is_unit
from ._algebra import log as log
from ._algebra import multiply as multiply
from ._algebra import norm as norm
from ._algebra import normalize as normalize
from ._algebra import power as power
from ._algebra import random as random
from ._euler import GimbalLockWarning as GimbalLockWarning
from ._euler import from_euler as from_euler
from ._euler import to_euler as to_euler
from ._rotation import from_axis_angle as from_axis_angle
from ._rotation import from_matrix as from_matrix
from ._rotation import from_rotvec as from_rotvec
from ._rotation import from_scipy as from_scipy
from ._rotation import from_two_vectors as from_two_vectors
from ._rotation import from_wxyz as from_wxyz
from ._rotation import rotate as rotate
from ._rotation import to_axis_angle as to_axis_angle
from ._rotation import to_matrix as to_matrix
from ._rotation import to_rotvec as to_rotvec
from ._rotation import to_scipy as to_scipy
from ._rotation import to_wxyz as to_wxyz
from .interpolate import angular_velocity as angular_velocity
from .interpolate import integrate as integrate
from .interpolate import nlerp as nlerp
from .interpolate import sample_tracks as sample_tracks
from .interpolate import slerp as slerp
from .interpolate import squad as squad
from .interpolate import squad_controls as squad_controls
from .interpolate import unflip as unflip

__version__ = "0.1.0"

__all__ = [
    # algebra
    "identity",
    "random",
    "multiply",
    "conjugate",
    "inverse",
    "norm",
    "normalize",
    "dot",
    "exp",
    "log",
    "power",
    "angle",
    "angle_between",
    "canonical",
    "is_unit",
    # rotation and conversion
    "rotate",
    "from_axis_angle",
    "to_axis_angle",
    "from_rotvec",
    "to_rotvec",
    "from_matrix",
    "to_matrix",
    "from_euler",
    "to_euler",
    "GimbalLockWarning",
    "from_two_vectors",
    "from_wxyz",
    "to_wxyz",
    "from_scipy",
    "to_scipy",
    # interpolation and motion
    "slerp",
    "nlerp",
    "squad",
    "squad_controls",
    "unflip",
    "sample_tracks",
    "angular_velocity",
    "integrate",
]

# entry points behind the scipy-compatible layer (quatkit.scipy)
from ._align import align_vectors as align_vectors  # noqa: E402
from ._davenport import from_davenport as from_davenport  # noqa: E402
from ._davenport import to_davenport as to_davenport  # noqa: E402
from ._mean import approx_equal as approx_equal  # noqa: E402
from ._mean import mean as mean  # noqa: E402
from ._mrp import from_mrp as from_mrp  # noqa: E402
from ._mrp import to_mrp as to_mrp  # noqa: E402

__all__ += [
    "align_vectors",
    "from_davenport",
    "to_davenport",
    "approx_equal",
    "mean",
    "from_mrp",
    "to_mrp",
]

# rigid transforms (rotation + translation): functions in the ``quatkit.rigid`` namespace
from . import rigid as rigid  # noqa: E402

__all__ += ["rigid"]
