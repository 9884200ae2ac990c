"""``Rotation``: scipy's ``scipy.spatial.transform.Rotation`` on quatkit's kernels.

Same API, semantics, exception types and messages as scipy 1.17 for NumPy inputs
(float64 throughout, as scipy; NaN propagates where scipy lets it). Every batch method is
one pass of a quatkit kernel (:mod:`quatkit.scipy._ops`). Taken from scipy as they are
(rare, non-batch): ``create_group`` (scipy's group tables, built through this class).

Internal interface (for the other classes of :mod:`quatkit.scipy`)
------------------------------------------------------------------
``Rotation._wrap(q)``
    classmethod: a ``Rotation`` holding ``q`` itself (no copy, no check). ``q`` must be
    a float64 ndarray of shape ``(..., 4)``, (x, y, z, w), already of unit norm (or NaN
    where scipy propagates NaN).
``r._quat``
    that ``(..., 4)`` float64 array. Treat it as read-only: only ``__setitem__`` writes
    into it, as scipy's does.
``single``
    a single rotation is a ``(4,)`` array (``r._quat.ndim == 1``); ``r.shape`` is
    ``r._quat.shape[:-1]`` (``()`` for a single one). There is no separate flag.
"""

from __future__ import annotations

import functools
import math
import re
import warnings

import numpy as np
from scipy._lib._util import check_random_state

try:  # scipy >= 1.15: the `rng` / `random_state` transition of Rotation.random
    from scipy._lib._util import _transition_to_rng
except ImportError:  # pragma: no cover - older scipy: `rng` as given

    def _transition_to_rng(old_name, position_num=None):
        return lambda fn: fn


from . import _ops

__all__ = ["Rotation"]

_F64 = np.dtype(np.float64)
_ND = np.ndarray
_DEG = math.pi / 180.0
_AXIS = {"x": 0, "y": 1, "z": 2}
_GIMBAL = (
    "Gimbal lock detected. Setting third angle to zero since it is not possible to "
    "uniquely determine all angles."
)


def _f64(x) -> np.ndarray:
    """``x`` as a float64 ndarray (scipy promotes every NumPy input to float64)."""
    if type(x) is _ND and x.dtype is _F64:
        return x
    a = np.asarray(x)
    if a.dtype.kind == "c":
        raise ValueError(f"Buffer dtype mismatch, expected 'const double' but got '{a.dtype}'")
    return a.astype(_F64, copy=False)


def _seq(seq: str, exact3: bool):
    """Axis indices (a read-only int64 array), intrinsic flag and the extrinsic order of
    the axes, with scipy's messages."""
    if not isinstance(seq, str):
        raise TypeError(f"Expected `seq` to be a string, got {type(seq).__name__}.")
    return _parse_seq(seq, exact3)


@functools.lru_cache(maxsize=128)
def _parse_seq(seq: str, exact3: bool):
    if exact3:
        if len(seq) != 3:
            raise ValueError(f"Expected 3 axes, got {seq}.")
    elif not 1 <= len(seq) <= 3:
        raise ValueError(
            f"Expected axis specification to be a non-empty string of upto 3 characters, got {seq}"
        )
    intrinsic = re.match(r"^[XYZ]{1,3}$", seq) is not None
    extrinsic = re.match(r"^[xyz]{1,3}$", seq) is not None
    if not (intrinsic or extrinsic):
        raise ValueError(
            f"Expected axes from `seq` to be from ['x', 'y', 'z'] or ['X', 'Y', 'Z'], got {seq}"
        )
    if any(seq[i] == seq[i + 1] for i in range(len(seq) - 1)):
        raise ValueError(f"Expected consecutive axes to be different, got {seq}")
    idx = [_AXIS[c] for c in seq.lower()]
    axes = np.array(idx, np.int64)
    axes.flags.writeable = False
    return axes, intrinsic, tuple(idx[::-1] if intrinsic else idx)


def _shape_msg(name: str, shape: tuple, k: int) -> str:
    if len(shape) <= 2:
        return f"Expected `{name}` to have shape ({k},) or (N, {k}), got {shape}"
    return f"Expected `{name}` to have shape (..., {k}), got {shape}"


def _count(shape: tuple):
    """scipy's wording for a batch in messages: a count for 1-D batches, else a shape."""
    return shape[0] if len(shape) == 1 else shape


class Rotation:
    """Rotations in 3 dimensions, with the API and semantics of scipy 1.17's
    ``scipy.spatial.transform.Rotation`` for NumPy inputs.

    Build one with the ``from_*`` constructors, ``identity``, ``random``,
    ``concatenate`` or ``align_vectors``. A rotation object holds a float64
    ``(..., 4)`` quaternion array (x, y, z, w), unit norm; a single rotation has shape
    ``()``.

    Examples
    --------
    >>> from quatkit.scipy import Rotation
    >>> r = Rotation.from_euler('z', 90, degrees=True)
    >>> np.round(r.apply([1.0, 0.0, 0.0]), 12)
    array([0., 1., 0.])
    >>> round(float((r * r).magnitude()), 12)
    3.14159265359
    """

    __slots__ = ("_quat", "__weakref__")

    def __init__(self, quat, normalize: bool = True, copy: bool = True, scalar_first: bool = False):
        q = _f64(quat)
        if q.ndim == 0 or q.shape[-1] != 4:
            raise ValueError(f"Expected `quat` to have shape (..., 4), got {q.shape}.")
        if scalar_first:
            q = np.roll(q, -1, axis=-1)  # a new array
        elif copy and not normalize and q is quat:
            q = q.copy()
        self._quat = _ops.normalize(q) if normalize else q

    @classmethod
    def _wrap(cls, q: np.ndarray) -> Rotation:
        r = object.__new__(cls)
        r._quat = q
        return r

    # ------------------------------------------------------------------ constructors

    @staticmethod
    def from_quat(quat, *, scalar_first: bool = False) -> Rotation:
        """Rotations from quaternions ``(..., 4)``, normalised (scalar last unless
        ``scalar_first``). A zero or NaN quaternion is a ``ValueError``.

        Examples
        --------
        >>> Rotation.from_quat([0, 0, 0, 2]).as_quat()
        array([0., 0., 0., 1.])
        """
        q = _f64(quat)
        if q.ndim == 0 or q.shape[-1] != 4:
            raise ValueError(f"Expected `quat` to have shape (..., 4), got {q.shape}.")
        if scalar_first:
            q = np.roll(q, -1, axis=-1)
        return Rotation._wrap(_ops.normalize(q))

    @staticmethod
    def from_matrix(matrix, *, assume_valid: bool = False) -> Rotation:
        """Rotations from ``(..., 3, 3)`` matrices; matrices that are not orthogonal are
        replaced by the nearest rotation matrix, a determinant ≤ 0 is a ``ValueError``;
        ``assume_valid=True`` skips both checks.

        Examples
        --------
        >>> Rotation.from_matrix(np.eye(3)).as_quat()
        array([0., 0., 0., 1.])
        """
        m = _f64(matrix)
        if m.ndim < 2 or m.shape[-2:] != (3, 3):
            raise ValueError(f"Expected `matrix` to have shape (3, 3) or (N, 3, 3), got {m.shape}")
        return Rotation._wrap(_ops.from_matrix(m, assume_valid))

    @staticmethod
    def from_rotvec(rotvec, degrees: bool = False) -> Rotation:
        """Rotations from rotation vectors ``(..., 3)`` (axis × angle).

        Examples
        --------
        >>> np.round(Rotation.from_rotvec([0, 0, np.pi]).as_quat(), 12)
        array([0., 0., 1., 0.])
        """
        rv = _f64(rotvec)
        if rv.ndim == 0 or rv.shape[-1] != 3:
            raise ValueError(_shape_msg("rot_vec", rv.shape, 3))
        return Rotation._wrap(_ops.from_rotvec(rv, _DEG if degrees else 1.0))

    @staticmethod
    def from_mrp(mrp) -> Rotation:
        """Rotations from modified Rodrigues parameters ``(..., 3)``.

        Examples
        --------
        >>> np.round(Rotation.from_mrp([0, 0, 1]).as_quat(), 12)
        array([0., 0., 1., 0.])
        """
        p = _f64(mrp)
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(_shape_msg("mrp", p.shape, 3))
        return Rotation._wrap(_ops.from_mrp(p))

    @staticmethod
    def from_euler(seq: str, angles, degrees: bool = False) -> Rotation:
        """Rotations from Euler angles: ``seq`` of 1 to 3 axes, ``'xyz'`` extrinsic,
        ``'XYZ'`` intrinsic; ``angles`` ``(..., len(seq))`` (a scalar or ``(1,)`` for a
        single one-axis rotation).

        Examples
        --------
        >>> np.round(Rotation.from_euler('z', 90, degrees=True).as_quat(), 6)
        array([0.      , 0.      , 0.707107, 0.707107])
        """
        axes, intrinsic, _ = _seq(seq, exact3=False)
        a = _f64(angles)
        if a.ndim == 0:
            a = a.reshape(1)
        if a.shape[-1] != len(axes):
            raise ValueError(
                "Expected last dimension of `angles` to match number of sequence axes "
                f"specified, got {a.shape[-1]}."
            )
        q = _ops.from_euler(a, axes, intrinsic, _DEG if degrees else 1.0)
        return Rotation._wrap(q)

    @staticmethod
    def from_davenport(axes, order: str, angles, degrees: bool = False) -> Rotation:
        """Rotations about 1 to 3 ``axes`` (consecutive ones orthogonal) by ``angles``,
        ``order`` ``'e'``/``'extrinsic'`` or ``'i'``/``'intrinsic'``.

        Examples
        --------
        >>> ex = [[1.0, 0, 0], [0, 1, 0], [0, 0, 1]]
        >>> r = Rotation.from_davenport(ex, 'e', [0.1, 0.2, 0.3])
        >>> bool(r.approx_equal(Rotation.from_euler('xyz', [0.1, 0.2, 0.3])))
        True
        """
        from ..euler import prepare_from_davenport

        q = prepare_from_davenport(_f64(axes), order, _f64(angles), degrees)
        return Rotation._wrap(q)

    @staticmethod
    def identity(num: int | None = None, *, shape=None) -> Rotation:
        """The identity rotation: single, ``num`` of them, or of batch ``shape``.

        Examples
        --------
        >>> Rotation.identity(2).as_quat()
        array([[0., 0., 0., 1.],
               [0., 0., 0., 1.]])
        """
        return Rotation._wrap(_identity(_batch(num, shape)))

    @staticmethod
    @_transition_to_rng("random_state", position_num=2)
    def random(num: int | None = None, rng=None, *, shape=None) -> Rotation:
        """Rotations drawn uniformly (normalised 4-D Gaussians from ``rng``: the same
        stream, so the same rotations, as scipy for the same seed).

        Examples
        --------
        >>> Rotation.random(3, rng=0).shape
        (3,)
        """
        bshape = _batch(num, shape)
        sample = check_random_state(rng).normal(size=bshape + (4,))
        return Rotation._wrap(_ops.normalize(sample))

    @staticmethod
    def concatenate(rotations) -> Rotation:
        """One object holding all ``rotations`` (Rotation objects, single or 1-D).

        Examples
        --------
        >>> Rotation.concatenate([Rotation.identity(), Rotation.identity(2)]).shape
        (3,)
        """
        if isinstance(rotations, Rotation):
            return Rotation._wrap(rotations._quat.copy())
        rotations = list(rotations)
        if not all(isinstance(x, Rotation) for x in rotations):
            raise TypeError("input must contain Rotation objects only")
        return Rotation._wrap(np.concatenate([np.atleast_2d(x._quat) for x in rotations]))

    @staticmethod
    def align_vectors(a, b, weights=None, return_sensitivity: bool = False):
        """The rotation that best maps the vectors ``b`` onto ``a`` (weighted Kabsch /
        Wahba): ``(rotation, rssd)`` or ``(rotation, rssd, sensitivity)``. See
        :func:`quatkit.align_vectors`.

        Examples
        --------
        >>> r, rssd = Rotation.align_vectors([[0, 1, 0]], [[1, 0, 0]])
        >>> np.round(r.apply([1.0, 0, 0]), 12)
        array([0., 1., 0.])
        """
        from ..align import _align

        w = None if weights is None else _f64(weights)
        q, rssd, sens = _align(_f64(a), _f64(b), w, return_sensitivity)
        if return_sensitivity:
            return Rotation._wrap(q), rssd, sens
        return Rotation._wrap(q), rssd

    @classmethod
    def create_group(cls, group: str, axis: str = "Z") -> Rotation:
        """A finite rotation group: ``'I'``, ``'O'``, ``'T'``, ``'Dn'``, ``'Cn'``
        (scipy's group tables, built through this class).

        Examples
        --------
        >>> len(Rotation.create_group('O'))
        24
        """
        from scipy.spatial.transform._rotation_groups import create_group

        return create_group(cls, group, axis=axis)

    # ------------------------------------------------------------------ conversions

    def as_quat(self, canonical: bool = False, *, scalar_first: bool = False) -> np.ndarray:
        """Quaternions ``(..., 4)``; ``canonical`` picks the sign with ``w ≥ 0``.

        Examples
        --------
        >>> Rotation.from_quat([0, 0, 0, -1]).as_quat(canonical=True)
        array([-0., -0., -0.,  1.])
        """
        q = _ops.canonical(self._quat) if canonical else self._quat.copy()
        if scalar_first:
            q = np.roll(q, 1, axis=-1)
        return q

    def as_matrix(self) -> np.ndarray:
        """Rotation matrices ``(..., 3, 3)``.

        Examples
        --------
        >>> Rotation.identity().as_matrix()
        array([[1., 0., 0.],
               [0., 1., 0.],
               [0., 0., 1.]])
        """
        return _ops.to_matrix(self._quat)

    def as_rotvec(self, degrees: bool = False) -> np.ndarray:
        """Rotation vectors ``(..., 3)``, angle in ``[0, π]``.

        Examples
        --------
        >>> np.round(Rotation.from_quat([0, 0, 1, 1]).as_rotvec(degrees=True), 9)
        array([ 0.,  0., 90.])
        """
        return _ops.to_rotvec(self._quat, 1.0 / _DEG if degrees else 1.0)

    def as_mrp(self) -> np.ndarray:
        """Modified Rodrigues parameters ``(..., 3)``, norm ≤ 1.

        Examples
        --------
        >>> np.round(Rotation.from_rotvec([0, 0, np.pi / 2]).as_mrp(), 12)
        array([0.        , 0.        , 0.41421356])
        """
        return _ops.to_mrp(self._quat)

    def as_euler(self, seq: str, degrees: bool = False, *, suppress_warnings: bool = False):
        """Euler angles ``(..., 3)`` for a 3-axis ``seq``; warns (``UserWarning``) at
        gimbal lock unless ``suppress_warnings``.

        Examples
        --------
        >>> np.round(Rotation.from_euler('xyz', [0.1, 0.2, 0.3]).as_euler('xyz'), 12)
        array([0.1, 0.2, 0.3])
        """
        _, intrinsic, order = _seq(seq, exact3=True)
        out, locked = _ops.to_euler(
            self._quat, order, not intrinsic, 1.0 / _DEG if degrees else 1.0
        )
        if locked and not suppress_warnings:
            warnings.warn(_GIMBAL, UserWarning, stacklevel=2)
        return out

    def as_davenport(
        self, axes, order: str, degrees: bool = False, *, suppress_warnings: bool = False
    ):
        """Angles ``(..., 3)`` about three ``axes`` (consecutive ones orthogonal).

        Examples
        --------
        >>> ex = [[1.0, 0, 0], [0, 1, 0], [0, 0, 1]]
        >>> r = Rotation.from_euler('xyz', [0.1, 0.2, 0.3])
        >>> np.round(r.as_davenport(ex, 'e'), 12)
        array([0.1, 0.2, 0.3])
        """
        from ..euler import davenport_angles

        out, locked = davenport_angles(self._quat, _f64(axes), order, degrees)
        if locked and not suppress_warnings:
            warnings.warn(_GIMBAL, UserWarning, stacklevel=2)
        return out

    # ------------------------------------------------------------------ operations

    def apply(self, vectors, inverse: bool = False) -> np.ndarray:
        """Rotate ``vectors`` ``(..., 3)`` (by the inverse with ``inverse=True``);
        batch shapes broadcast.

        Examples
        --------
        >>> r = Rotation.from_rotvec([0, 0, np.pi / 2])
        >>> np.round(r.apply([[1.0, 0, 0], [0, 1.0, 0]]), 12)
        array([[ 0.,  1.,  0.],
               [-1.,  0.,  0.]])
        """
        q = self._quat
        v = vectors if type(vectors) is _ND and vectors.dtype is _F64 else _f64(vectors)
        if q.ndim == 1 and v.shape == (3,):  # the one-element call, kept short
            out = np.empty(3)
            _ops._kc.rotate1(q, v, out, -1.0 if inverse else 1.0)
            return out
        if v.ndim == 0 or v.shape[-1] != 3:
            raise ValueError(f"Expected input of shape (..., 3), got {v.shape}.")
        if v.ndim == 1:  # scipy treats one vector as a batch of one
            v = v.reshape(1, 3)
        out = _ops.apply(q, v, inverse)
        if out is None:
            qs, vs = q.shape[:-1], v.shape[:-1]
            if len(qs) <= 1 and len(vs) <= 1:
                raise ValueError(f"Cannot broadcast {qs[0]} rotations to {vs[0]} vectors.")
            raise ValueError(f"Cannot broadcast {qs} rotations to {vs} vectors.")
        return out

    def __mul__(self, other):
        """Composition: ``(p * q).apply(v) == p.apply(q.apply(v))``; batch shapes
        broadcast. A scipy ``Rotation`` on either side is a ``TypeError``: convert it
        with :meth:`from_scipy` first.

        Examples
        --------
        >>> r = Rotation.from_rotvec([0, 0, np.pi / 4])
        >>> np.round((r * r).as_rotvec(), 12)
        array([0.        , 0.        , 1.57079633])
        """
        if not isinstance(other, Rotation):
            _refuse_scipy(other)
            return NotImplemented
        q = _ops.compose(self._quat, other._quat)
        if q is None:
            raise ValueError(
                f"Cannot broadcast {self._quat.shape[:-1]} rotations in first to "
                f"{other._quat.shape[:-1]} rotations in second object."
            )
        return type(self)._wrap(q)

    def __rmul__(self, other):
        _refuse_scipy(other)
        return NotImplemented

    def __pow__(self, n, modulus=None) -> Rotation:
        """``n``-fold composition (fractional: along the shortest path), as scipy.

        Examples
        --------
        >>> r = Rotation.from_rotvec([0, 0, 1.0])
        >>> np.round((r ** 0.5).as_rotvec(), 12)
        array([0. , 0. , 0.5])
        """
        if modulus is not None:
            raise NotImplementedError("modulus not supported")
        if isinstance(n, np.ndarray):
            if n.shape == (1,):
                n = n[0]
            elif n.ndim != 0:
                raise ValueError("Array exponent must be a scalar")
        q = self._quat
        if n == 0:
            return type(self)._wrap(_identity(q.shape[:-1]))
        if n == -1:
            return self.inv()
        if n == 1:
            return type(self)._wrap(q.copy())
        return type(self)._wrap(_ops.power(q, float(n)))

    def inv(self) -> Rotation:
        """The inverse rotations.

        Examples
        --------
        >>> r = Rotation.from_rotvec([0, 0, 1.0])
        >>> np.round(r.inv().as_rotvec(), 12)
        array([-0., -0., -1.])
        """
        return type(self)._wrap(_ops.inv(self._quat))

    def magnitude(self):
        """Rotation angles in ``[0, π]``.

        Examples
        --------
        >>> float(Rotation.from_rotvec([0, 0, 2.0]).magnitude())
        2.0
        """
        m = _ops.magnitude(self._quat)
        return m[()] if m.ndim == 0 else m

    def approx_equal(self, other: Rotation, atol=None, degrees: bool = False):
        """Whether each rotation is within ``atol`` (radians, or degrees; default 1e-8
        rad) of ``other``: the angle of ``other * self.inv()``.

        Examples
        --------
        >>> r = Rotation.from_rotvec([0, 0, 1.0])
        >>> bool(r.approx_equal(Rotation.from_rotvec([0, 0, 1.0 + 1e-10])))
        True
        """
        if atol is None:
            if degrees:
                warnings.warn(
                    "atol must be set to use the degrees flag, defaulting to 1e-8 radians.",
                    stacklevel=2,
                )
            atol = 1e-8
        elif degrees:
            atol = atol * _DEG
        a, b = self._quat, other._quat
        if a.ndim <= 2 and b.ndim <= 2:  # as scipy: single rotations count as one of many
            a, b = np.atleast_2d(a), np.atleast_2d(b)
        d = _ops.compose(b, _ops.inv(a))
        if d is None:
            raise ValueError(
                "Expected broadcastable shapes in both rotations, got "
                f"{_count(self._quat.shape[:-1])} rotations in first and "
                f"{_count(other._quat.shape[:-1])} rotations in second object."
            )
        m = _ops.magnitude(d) < atol
        return m[()] if m.ndim == 0 else m

    def mean(self, weights=None, axis=None) -> Rotation:
        """Weighted chordal L2 mean over ``axis`` (default: all batch axes). See
        :func:`quatkit.mean`.

        Examples
        --------
        >>> r = Rotation.from_euler('z', [[-10], [10]], degrees=True)
        >>> np.round(r.mean().as_euler('xyz', degrees=True), 9)
        array([0., 0., 0.])
        """
        from ..algebra import _mean

        # as scipy, a single rotation averages as a batch of one
        return type(self)._wrap(_mean(np.atleast_2d(self._quat), weights, axis))

    def reduce(self, left=None, right=None, return_indices: bool = False):
        """Reduce this rotation with the groups ``left`` and ``right``: ``q = l * p * r``
        with the smallest magnitude, as scipy.

        Examples
        --------
        >>> g = Rotation.create_group('C4')
        >>> r = Rotation.from_euler('z', 100, degrees=True)
        >>> np.round(r.reduce(g).as_euler('xyz', degrees=True), 9)
        array([ 0.,  0., 10.])
        """
        from ._reduce import reduce

        lq = left.as_quat() if left is not None else None
        rq = right.as_quat() if right is not None else None
        q, li, ri = reduce(self._quat, lq, rq)
        rot = type(self)._wrap(q)
        if return_indices:
            return rot, (li if left is not None else None), (ri if right is not None else None)
        return rot

    # ------------------------------------------------------------------ container

    @property
    def single(self) -> bool:
        """Whether this instance represents a single rotation."""
        return self._quat.ndim == 1

    @property
    def shape(self) -> tuple:
        """The shape of the rotation's leading dimensions."""
        return self._quat.shape[:-1]

    def __len__(self) -> int:
        if self._quat.ndim == 1:
            raise TypeError("Single rotation has no len().")
        return self._quat.shape[0]

    def __bool__(self) -> bool:
        return True

    def __iter__(self):
        if self._quat.ndim == 1:
            raise TypeError("Single rotation is not iterable.")
        for i in range(self._quat.shape[0]):
            yield type(self)._wrap(self._quat[i].copy())

    def __getitem__(self, indexer) -> Rotation:
        q = self._quat
        if q.ndim == 1:
            raise TypeError("Single rotation is not subscriptable.")
        if isinstance(indexer, np.ndarray) and indexer.dtype.kind in "iu":
            if q.shape[0] == 0:
                raise IndexError("cannot do a non-empty take from an empty axes.")
            return type(self)._wrap(np.take(q, indexer, axis=0))
        if isinstance(indexer, tuple):
            return type(self)._wrap(np.array(q[indexer + (Ellipsis,)]))
        return type(self)._wrap(np.array(q[indexer, ...]))

    def __setitem__(self, indexer, value: Rotation) -> None:
        if self._quat.ndim == 1:
            raise TypeError("Single rotation is not subscriptable.")
        if not isinstance(value, Rotation):
            raise TypeError("value must be a Rotation object")
        q = self._quat.copy()
        if isinstance(indexer, tuple):
            q[indexer + (Ellipsis,)] = value._quat
        else:
            q[indexer, ...] = value._quat
        self._quat = q

    def __getstate__(self):
        return (self._quat, self._quat.ndim == 1)

    def __setstate__(self, state) -> None:
        quat, _single = state
        self._quat = np.array(quat, dtype=_F64, copy=True)

    def __repr__(self) -> str:
        m = f"{self.as_matrix()!r}".splitlines()
        m[1:] = [" " * 21 + m[i] for i in range(1, len(m))]
        return "Rotation.from_matrix(" + "\n".join(m) + ")"

    # ------------------------------------------------------------------ interop

    @staticmethod
    def from_scipy(rotation) -> Rotation:
        """The same rotations as a ``scipy.spatial.transform.Rotation`` (copied).

        Examples
        --------
        >>> from scipy.spatial.transform import Rotation as SciPyRotation
        >>> Rotation.from_scipy(SciPyRotation.identity()).as_quat()
        array([0., 0., 0., 1.])
        """
        from scipy.spatial.transform._rotation import Rotation as _SR

        if not isinstance(rotation, _SR):
            raise TypeError(
                f"Expected `rotation` to be a scipy Rotation, got {type(rotation).__name__}."
            )
        return Rotation._wrap(np.array(rotation.as_quat(), dtype=_F64))

    def to_scipy(self):
        """These rotations as a ``scipy.spatial.transform.Rotation``.

        Examples
        --------
        >>> Rotation.identity().to_scipy().as_rotvec()
        array([0., 0., 0.])
        """
        from scipy.spatial.transform._rotation import Rotation as _SR

        return _SR.from_quat(self._quat)


def _refuse_scipy(other) -> None:
    """A clear error for ``quatkit.scipy`` × ``scipy.spatial.transform`` objects (without
    it Python reports "unsupported operand type(s) for *: 'Rotation' and 'Rotation'")."""
    cls = type(other)
    if cls.__module__.startswith("scipy.spatial.transform"):
        raise TypeError(
            f"Cannot compose a quatkit.scipy object with a scipy {cls.__name__}: convert "
            "it first with quatkit.scipy.Rotation.from_scipy(r) (or the quatkit object "
            "with .to_scipy())."
        )


def _batch(num, shape) -> tuple:
    if num is not None and shape is not None:
        raise ValueError("Only one of `num` or `shape` can be specified.")
    if num is not None:
        return (num,) if isinstance(num, (int, np.integer)) else _shape(num)
    if shape is None:
        return ()
    return _shape(shape)


def _shape(shape) -> tuple:
    if isinstance(shape, (int, np.integer)):
        return (int(shape),)
    if isinstance(shape, tuple) and all(isinstance(s, (int, np.integer)) for s in shape):
        return tuple(int(s) for s in shape)
    raise ValueError("`shape` must be an int or a tuple of ints or None.")


def _identity(bshape: tuple) -> np.ndarray:
    q = np.zeros(bshape + (4,), _F64)
    q[..., 3] = 1.0
    return q


def _warmup(dtype: np.dtype, n: int) -> None:
    """Call every batch method of Rotation and Slerp once, and the functional entry points
    behind them (``quatkit warmup`` compiles their kernels; the layer is float64 only, as
    scipy, so float32 warms only the functional ones that keep float32)."""
    import quatkit as qk

    from ._slerp import Slerp

    rng = np.random.default_rng(0)
    q = rng.normal(size=(n, 4))
    if dtype != _F64:
        q32 = q.astype(dtype)
        qk.from_mrp(qk.to_mrp(q32))
        qk.mean(q32)
        return
    r = Rotation.from_quat(q)
    v = rng.normal(size=(n, 3))
    for inv in (False, True):
        r.apply(v, inverse=inv)
        r[0].apply(v, inverse=inv)
    r[0].apply(v[0])
    r * r
    r * r[0]
    r.inv()
    r**0.5
    r.magnitude()
    r.approx_equal(r)
    r.mean()
    r.as_matrix()
    Rotation.from_matrix(r.as_matrix())
    Rotation.from_rotvec(r.as_rotvec())
    Rotation.from_mrp(r.as_mrp())
    r.as_quat(canonical=True)
    for seq in ("xyz", "XYZ", "z"):
        Rotation.from_euler(seq, rng.normal(size=(n, len(seq))))
    r.as_euler("xyz", suppress_warnings=True)
    Rotation.from_davenport(np.eye(3), "e", rng.normal(size=(n, 3)))
    r.as_davenport(np.eye(3), "e", suppress_warnings=True)
    times = np.arange(n + 1.0)
    Slerp(times, Rotation.from_quat(rng.normal(size=(n + 1, 4))))(times[:-1] + 0.5)
    qk.align_vectors(v[:3], v[:3])
