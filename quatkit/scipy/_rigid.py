"""``RigidTransform``: scipy's ``scipy.spatial.transform.RigidTransform`` on quatkit's
kernels.

A transform holds a unit quaternion array ``_q`` of shape ``(..., 4)`` and a translation
array ``_t`` of shape ``(..., 3)`` (float64, same batch shape; a single transform has
``_q.ndim == 1``), and every batch method calls the functions of :mod:`quatkit.rigid`
(compose, inverse, apply, matrices, exponential coordinates, dual quaternions, powers),
skipping their NaN refusal since scipy propagates NaN. scipy keeps 4×4 matrices instead;
the results agree to rounding.

Differences from scipy, all for unusual input:

* ``RigidTransform(matrix, normalize=False)`` with a rotation block that is not
  orthogonal keeps the nearest rotation, not the block itself; with ``copy=False`` the
  given array is held, ``as_matrix`` returns it as it is now, and the other methods use
  the rotation nearest to its current rotation block.
* ``mean`` delegates the rotation part to :meth:`quatkit.scipy.Rotation.mean`.

Objects of this module and of scipy do not mix (as for ``Rotation``): composing with a
scipy ``RigidTransform`` (either order) is a ``TypeError`` that says how to convert, and
so is a scipy ``Rotation`` given to ``from_rotation`` or ``from_components``; convert
with :meth:`RigidTransform.from_scipy`, :meth:`RigidTransform.to_scipy` and
``Rotation.from_scipy``.
"""

from __future__ import annotations

import numpy as np

from .. import rigid as _r
from ._rotation import Rotation

__all__ = ["RigidTransform", "normalize_dual_quaternion"]

_F64 = np.float64


def _f64(x) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype != _F64:
        a = a.astype(_F64)
    return a


def _shepperd_sign(q: np.ndarray) -> np.ndarray:
    """``±q`` with the sign scipy's matrix-to-quaternion conversion gives: its largest
    component (the first of equals) positive."""
    if q.size == 0:
        return q.copy()
    k = np.argmax(q * q, axis=-1)[..., None]
    s = np.where(np.take_along_axis(q, k, axis=-1) < 0, -1.0, 1.0)
    return q * s


def _rotation_quat(rotation) -> np.ndarray:
    if isinstance(rotation, Rotation):
        return rotation._quat
    hint = ""
    if type(rotation).__module__.startswith("scipy."):
        hint = " (convert a scipy object with `quatkit.scipy.Rotation.from_scipy`)"
    raise TypeError(f"Expected `rotation` to be a `Rotation` instance, got {type(rotation)}{hint}.")


def _refuse_scipy(other) -> None:
    """A clear error for composing with scipy's objects (Python's own would read
    "unsupported operand type(s) for *: 'RigidTransform' and 'RigidTransform'")."""
    cls = type(other)
    if cls.__module__.startswith("scipy.spatial.transform"):
        raise TypeError(
            f"Cannot compose a quatkit.scipy RigidTransform with a scipy {cls.__name__}: "
            "convert it first with quatkit.scipy.RigidTransform.from_scipy(tf) (or the "
            "quatkit object with .to_scipy())."
        )


def normalize_dual_quaternion(dual_quat) -> np.ndarray:
    """Normalize dual quaternions (scipy's ``normalize_dual_quaternion``)."""
    return _r._normalize_dual_quat(np.ascontiguousarray(_f64(dual_quat)))


class RigidTransform:
    """Rigid transforms in 3 dimensions, with the API and semantics of scipy 1.17's
    ``scipy.spatial.transform.RigidTransform`` for NumPy inputs.

    Create them with the ``from_...`` methods.

    Examples
    --------
    >>> import numpy as np
    >>> from quatkit.scipy import RigidTransform, Rotation
    >>> tf = RigidTransform.from_components([1, 2, 3], Rotation.from_euler("z", 90, degrees=True))
    >>> np.round(tf.apply([1, 0, 0]), 12)
    array([1., 3., 3.])
    >>> np.round((tf * tf.inv()).as_matrix(), 12)[:3, 3]
    array([0., 0., 0.])
    """

    __slots__ = ("_q", "_t", "_m", "__weakref__")

    def __init__(self, matrix, normalize: bool = True, copy: bool = True):
        m = _f64(matrix)
        if m.ndim < 2 or m.shape[-2:] != (4, 4):
            raise ValueError(f"Expected `matrix` to have shape (..., 4, 4), got {m.shape}.")
        ok = np.all(m[..., 3, :] == np.array([0.0, 0.0, 0.0, 1.0]), axis=-1)
        if not np.all(ok):
            # scipy's two backends word it apart: an int index and a full stop for up to
            # one batch axis, a tuple index beyond
            if m.ndim <= 3:
                idx = int(np.flatnonzero(~ok)[0])
                vals = m.reshape(-1, 4, 4)[idx, 3]
                end = "."
            else:
                idx = tuple(int(i[0]) for i in np.nonzero(~ok))
                vals = m[idx + (3, Ellipsis)]
                end = ""
            raise ValueError(
                f"Expected last row of transformation matrix {idx} to be "
                f"exactly [0, 0, 0, 1], got {vals}{end}"
            )
        self._m = None
        if normalize:
            q = Rotation.from_matrix(m[..., :3, :3])._quat
        elif not copy and isinstance(matrix, np.ndarray) and matrix is m:
            self._m = m
            return
        else:
            q = Rotation.from_matrix(m[..., :3, :3], assume_valid=True)._quat
        self._q = np.ascontiguousarray(q)
        self._t = np.ascontiguousarray(m[..., :3, 3])

    # -- internal --------------------------------------------------------------------

    @classmethod
    def _from_parts(cls, q: np.ndarray, t: np.ndarray) -> RigidTransform:
        tf = object.__new__(cls)
        tf._q = q
        tf._t = t
        tf._m = None
        return tf

    def _parts(self) -> tuple[np.ndarray, np.ndarray]:
        if self._m is None:
            return self._q, self._t
        m = self._m
        q = Rotation.from_matrix(m[..., :3, :3], assume_valid=True)._quat
        return np.ascontiguousarray(q), np.ascontiguousarray(m[..., :3, 3])

    def _own(self) -> None:
        """Hold quaternion and translation arrays of its own (before writing into them)."""
        q, t = self._parts()
        self._q, self._t, self._m = q.copy(), t.copy(), None

    @property
    def _matrix(self) -> np.ndarray:
        return self.as_matrix()

    # -- constructors ----------------------------------------------------------------

    @staticmethod
    def from_matrix(matrix) -> RigidTransform:
        """Initialize from 4×4 transformation matrices (rotation block orthonormalized).

        Examples
        --------
        >>> tf = RigidTransform.from_matrix(np.diag([2.0, 2, 2, 1]))
        >>> tf.as_matrix()[:3, :3]
        array([[1., 0., 0.],
               [0., 1., 0.],
               [0., 0., 1.]])
        """
        return RigidTransform(matrix, normalize=True, copy=True)

    @staticmethod
    def from_rotation(rotation) -> RigidTransform:
        """Initialize from rotations, without a translation."""
        q = np.array(_rotation_quat(rotation), dtype=_F64)
        return RigidTransform._from_parts(q, np.zeros(q.shape[:-1] + (3,)))

    @staticmethod
    def from_translation(translation) -> RigidTransform:
        """Initialize from translation vectors ``(..., 3)``, without a rotation."""
        t = _f64(translation)
        if t.ndim == 0 or t.shape[-1] != 3:
            raise ValueError(f"Expected `translation` to have shape (..., 3), got {t.shape}.")
        q = np.zeros(t.shape[:-1] + (4,))
        q[..., 3] = 1.0
        return RigidTransform._from_parts(q, np.array(t, dtype=_F64))

    @staticmethod
    def from_components(translation, rotation) -> RigidTransform:
        """Initialize from translations and rotations (rotation first, then translation);
        their shapes broadcast.

        Examples
        --------
        >>> r = Rotation.from_euler("z", [[0], [90]], degrees=True)
        >>> tf = RigidTransform.from_components([1.0, 0, 0], r)
        >>> tf.shape, np.round(tf.apply([1.0, 0, 0]), 12)
        ((2,), array([[2., 0., 0.],
               [1., 1., 0.]]))
        """
        return RigidTransform.from_translation(translation) * RigidTransform.from_rotation(rotation)

    @staticmethod
    def from_exp_coords(exp_coords) -> RigidTransform:
        """Initialize from exponential coordinates ``[rx, ry, rz, vx, vy, vz]``.

        Examples
        --------
        >>> RigidTransform.from_exp_coords([0, 0, 0, 4.3, -2, 3.4]).translation
        array([ 4.3, -2. ,  3.4])
        """
        xi = _f64(exp_coords)
        if xi.ndim == 0 or xi.shape[-1] != 6:
            raise ValueError(f"Expected `exp_coords` to have shape (..., 6), got {xi.shape}.")
        return RigidTransform._from_parts(*_r._from_exp_coords(np.ascontiguousarray(xi)))

    @staticmethod
    def from_dual_quat(dual_quat, *, scalar_first: bool = False) -> RigidTransform:
        """Initialize from dual quaternions ``(..., 8)`` (real part first), normalised.

        Examples
        --------
        >>> RigidTransform.from_dual_quat([0, 0, 0, 1, 0.5, 0, 0, 0]).translation
        array([1., 0., 0.])
        """
        dq = _f64(dual_quat)
        if dq.ndim == 0 or dq.shape[-1] != 8:
            raise ValueError(f"Expected `dual_quat` to have shape (..., 8), got {dq.shape}.")
        return RigidTransform._from_parts(
            *_r._from_dual_quat(np.ascontiguousarray(dq), bool(scalar_first))
        )

    @staticmethod
    def identity(num: int | None = None, *, shape=None) -> RigidTransform:
        """Identity transforms: one (default), ``num`` of them or an array of ``shape``."""
        if num is not None and shape is not None:
            raise ValueError("Only one of `num` and `shape` can be specified.")
        if num is None and shape is None:
            shape = ()
        elif num is not None:
            shape = (num,)
        elif isinstance(shape, int):
            shape = (shape,)
        elif not isinstance(shape, tuple):
            raise ValueError("`shape` must be an int or a tuple of ints or None.")
        q = np.zeros(shape + (4,))
        q[..., 3] = 1.0
        return RigidTransform._from_parts(q, np.zeros(shape + (3,)))

    @staticmethod
    def concatenate(transforms) -> RigidTransform:
        """Concatenate transforms along their first axis (single ones count as one).

        Examples
        --------
        >>> tf = RigidTransform.concatenate([RigidTransform.identity(), RigidTransform.identity(2)])
        >>> len(tf)
        3
        """
        if isinstance(transforms, RigidTransform):
            q, t = transforms._parts()
            return RigidTransform._from_parts(q.copy(), t.copy())
        if not all(isinstance(x, RigidTransform) for x in transforms):
            raise TypeError("input must contain RigidTransform objects only")
        parts = [x._parts() for x in transforms]
        if not parts:
            raise IndexError("list index out of range")  # as scipy, which reads the first
        q = np.concatenate([np.atleast_2d(p[0]) for p in parts])
        t = np.concatenate([np.atleast_2d(p[1]) for p in parts])
        return RigidTransform._from_parts(q, t)

    @classmethod
    def from_scipy(cls, transform) -> RigidTransform:
        """The same transforms as a scipy ``RigidTransform`` (copied)."""
        from scipy.spatial.transform import RigidTransform as _SciTf

        if not isinstance(transform, _SciTf):
            raise TypeError(
                "Expected `transform` to be a scipy RigidTransform, got "
                f"{type(transform).__name__}."
            )
        t, r = transform.as_components()
        return cls._from_parts(np.array(_f64(r.as_quat())), np.array(_f64(t)))

    def to_scipy(self):
        """These transforms as a scipy ``RigidTransform``."""
        from scipy.spatial.transform import RigidTransform as _SciTf
        from scipy.spatial.transform import Rotation as _SciRot

        q, t = self._parts()
        return _SciTf.from_components(t, _SciRot.from_quat(q))

    # -- representations -------------------------------------------------------------

    def __repr__(self) -> str:
        m = f"{self.as_matrix()!r}".splitlines()
        m[1:] = [" " * 27 + line for line in m[1:]]
        return "RigidTransform.from_matrix(" + "\n".join(m) + ")"

    def as_matrix(self) -> np.ndarray:
        """4×4 transformation matrices ``(..., 4, 4)``."""
        if self._m is not None:
            return self._m.copy()
        return _r._to_matrix(self._q, self._t)

    def as_components(self):
        """``(translation, rotation)``: the rotation is applied first."""
        return self.translation, self.rotation

    def as_exp_coords(self) -> np.ndarray:
        """Exponential coordinates ``(..., 6)``: rotation vector, then translation part.

        Examples
        --------
        >>> RigidTransform.from_translation([1.0, 2, 3]).as_exp_coords()
        array([0., 0., 0., 1., 2., 3.])
        """
        return _r._to_exp_coords(*self._parts())

    def as_dual_quat(self, *, scalar_first: bool = False) -> np.ndarray:
        """Unit dual quaternions ``(..., 8)``, real part first.

        Examples
        --------
        >>> RigidTransform.identity().as_dual_quat(scalar_first=True)
        array([1., 0., 0., 0., 0., 0., 0., 0.])
        """
        q, t = self._parts()
        return _r._to_dual_quat(_shepperd_sign(q), t, bool(scalar_first))

    @property
    def rotation(self) -> Rotation:
        """The rotation component (a ``quatkit.scipy.Rotation``)."""
        return Rotation._wrap(_shepperd_sign(self._parts()[0]))

    @property
    def translation(self) -> np.ndarray:
        """The translation component ``(..., 3)`` (a copy)."""
        return self._parts()[1].copy()

    @property
    def single(self) -> bool:
        """Whether this instance is a single transform."""
        return self._parts()[0].ndim == 1

    @property
    def shape(self) -> tuple:
        """The shape of the transforms' leading dimensions."""
        return self._parts()[0].shape[:-1]

    def __len__(self) -> int:
        if self.single:
            raise TypeError("Single transform has no len")
        return self._parts()[0].shape[0]

    def __reduce__(self):
        q, t = self._parts()
        return (RigidTransform._from_parts, (q, t))

    def __iter__(self):
        if self.single:
            raise TypeError("Single transform is not iterable.")
        q, t = self._parts()
        for i in range(q.shape[0]):
            yield RigidTransform._from_parts(q[i].copy(), t[i].copy())

    # -- indexing --------------------------------------------------------------------

    def __getitem__(self, indexer) -> RigidTransform:
        if self.single:
            raise TypeError("Single transform is not subscriptable.")
        q, t = self._parts()
        if isinstance(indexer, np.ndarray) and indexer.dtype == bool:
            return RigidTransform._from_parts(q[indexer], t[indexer])
        if isinstance(indexer, np.ndarray) and indexer.dtype.kind in "iu":
            if q.shape[0] == 0:
                raise IndexError("cannot take from an empty array")
            return RigidTransform._from_parts(
                np.take(q, indexer, axis=0), np.take(t, indexer, axis=0)
            )
        return RigidTransform._from_parts(np.array(q[indexer, ...]), np.array(t[indexer, ...]))

    def __setitem__(self, indexer, value: RigidTransform) -> None:
        if self.single:
            raise TypeError("Single transform is not subscriptable.")
        if not isinstance(value, RigidTransform):
            raise TypeError("value must be a RigidTransform object")
        vq, vt = value._parts()
        self._own()
        if indexer is Ellipsis or (isinstance(indexer, np.ndarray) and indexer.dtype == bool):
            self._q[indexer] = vq
            self._t[indexer] = vt
        else:
            self._q[indexer, ...] = vq
            self._t[indexer, ...] = vt

    # -- operations ------------------------------------------------------------------

    def __mul__(self, other) -> RigidTransform:
        """Composition: ``(p * q).apply(v) == p.apply(q.apply(v))``; shapes broadcast.

        Examples
        --------
        >>> p = RigidTransform.from_translation([1.0, 0, 0])
        >>> (p * p).translation
        array([2., 0., 0.])
        """
        if not isinstance(other, RigidTransform):
            _refuse_scipy(other)
            return NotImplemented
        (q1, t1), (q2, t2) = self._parts(), other._parts()
        s1, s2 = q1.shape[:-1] or (1,), q2.shape[:-1] or (1,)
        try:
            _r._bshape(s1, s2)
        except ValueError:
            raise ValueError(
                f"Cannot broadcast {s1} transforms in first to {s2} transforms in second object."
            ) from None
        return RigidTransform._from_parts(*_r._compose(q1, t1, q2, t2))

    def __rmul__(self, other):
        _refuse_scipy(other)
        return NotImplemented

    def __pow__(self, n) -> RigidTransform:
        """Compose with itself ``n`` times (fractional ``n``: screw interpolation), as
        ``from_exp_coords(n * as_exp_coords())``.

        Examples
        --------
        >>> (RigidTransform.from_translation([2.0, 4, 6]) ** 0.5).translation
        array([1., 2., 3.])
        """
        return RigidTransform._from_parts(*_r._power(*self._parts(), float(n)))

    def inv(self) -> RigidTransform:
        """The inverse transforms.

        Examples
        --------
        >>> RigidTransform.from_translation([1.0, 2, 3]).inv().translation
        array([-1., -2., -3.])
        """
        return RigidTransform._from_parts(*_r._inverse(*self._parts()))

    def apply(self, vector, inverse: bool = False) -> np.ndarray:
        """``translation + rotation.apply(vector)`` (``inverse``: the inverse transform);
        transform and vector shapes broadcast.

        Examples
        --------
        >>> tf = RigidTransform.from_translation([1.0, 2, 3])
        >>> tf.apply([[1, 0, 0], [0, 1, 0]])
        array([[2., 2., 3.],
               [1., 3., 3.]])
        >>> tf.apply([1, 0, 0], inverse=True)
        array([ 0., -2., -3.])
        """
        v = _f64(vector)
        q, t = self._parts()
        if v.ndim == 0 or v.shape[-1] != 3:
            if q.ndim <= 2 and v.ndim < 3:  # scipy's wording for its compiled backend
                raise ValueError(f"Expected vector to have shape (N, 3), or (3,), got {v.shape}.")
            raise ValueError(f"Expected vector to have shape (..., 3), got {v.shape}.")
        try:
            _r._bshape(q.shape[:-1], v.shape[:-1])
        except ValueError:
            raise ValueError(
                f"operands could not be broadcast together: {q.shape[:-1]} transforms, "
                f"vectors of shape {v.shape}"
            ) from None
        return _r._apply(q, t, v, bool(inverse))

    def mean(self, weights=None, axis=None) -> RigidTransform:
        """Mean of the transforms: chordal L2 mean of the rotations, (weighted) mean of
        the translations."""
        q, t = self._parts()
        nd = q.ndim - 1
        if q.ndim > 1 and q.shape[0] == 0:
            raise ValueError("Mean of an empty transform set is undefined.")
        if axis is None:
            axes = tuple(range(nd))
        elif isinstance(axis, int):
            axes = (axis,)
        elif isinstance(axis, tuple):
            axes = axis
        else:
            raise ValueError("`axis` must be None, int, or tuple of ints.")
        if axes != () and (min(axes) < -nd or max(axes) > nd - 1):
            raise ValueError(
                f"axis {axes} is out of bounds for transform with shape {q.shape[:-1]}."
            )
        axes = tuple(sorted(set(a % nd for a in axes))) if nd else ()
        r = Rotation._wrap(q)
        if weights is None:
            r_mean = r.mean(axis=axis)
            t_mean = np.mean(t, axis=axes) if axes else t.copy()
        else:
            w = _f64(weights)
            if np.any(w < 0):
                raise ValueError("`weights` must be non-negative.")
            if w.shape != q.shape[:-1]:
                raise ValueError(
                    f"Expected `weights` to match transform shape, got shape {w.shape} "
                    f"for {q.shape[:-1]} transformations."
                )
            r_mean = r.mean(weights=w, axis=axis)
            t_mean = np.sum(t * w[..., None], axis=axes) / np.sum(w[..., None], axis=axes)
        return RigidTransform._from_parts(
            np.ascontiguousarray(r_mean._quat), np.ascontiguousarray(t_mean)
        )
