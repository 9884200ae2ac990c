"""The weighted sum of outer products ``Σ wᵢ qᵢ qᵢᵀ`` behind the chordal L2 mean of
rotations (Markley, Cheng, Crassidis & Oshman, "Averaging quaternions", J. Guidance
30(4), 2007): the mean is the eigenvector of its largest eigenvalue."""

from __future__ import annotations

from numba import prange

from ._jit import batch

# Elements per partial sum: the partial sums are added in Python (pairwise by NumPy).
CHUNK = 1 << 14


@batch
def outer_sums(q, w, weighted, part):
    """``part[g, c]`` = the 10 distinct entries (xx, xy, xz, xw, yy, yz, yw, zz, zw, ww)
    of ``Σ w q qᵀ`` over chunk ``c`` of group ``g``: ``q`` is ``(G, M, 4)``, ``w``
    ``(G, M)`` (read only when ``weighted``), ``part`` ``(G, C, 10)``."""
    ng, nc = part.shape[0], part.shape[1]
    m = q.shape[1]
    for job in prange(ng * nc):
        g = job // nc
        c = job - g * nc
        lo = c * CHUNK
        hi = min(m, lo + CHUNK)
        sxx = sxy = sxz = sxw = syy = syz = syw = szz = szw = sww = 0.0
        for i in range(lo, hi):
            x, y, z, v = q[g, i, 0], q[g, i, 1], q[g, i, 2], q[g, i, 3]
            if weighted:
                k = w[g, i]
                wx, wy, wz, wv = k * x, k * y, k * z, k * v
            else:
                wx, wy, wz, wv = x, y, z, v
            sxx += wx * x
            sxy += wx * y
            sxz += wx * z
            sxw += wx * v
            syy += wy * y
            syz += wy * z
            syw += wy * v
            szz += wz * z
            szw += wz * v
            sww += wv * v
        p = part[g, c]
        p[0], p[1], p[2], p[3], p[4] = sxx, sxy, sxz, sxw, syy
        p[5], p[6], p[7], p[8], p[9] = syz, syw, szz, szw, sww
    return 0
