"""Mechanics of a packing: the exact Hessian, vibrational modes and elastic moduli.

Coordinates q = (x_0, y_0, s_0, x_1, y_1, s_1, ...) with s_i = R_i u_i, the arc length
(its generalised force is tau_i / R_i).  For a contact (i, j) with d = x_j - x_i (minimum
image), r = |d|, n = d / r, t = (-n_y, n_x), R = R_i + R_j, theta = atan2(d_y, d_x),
omega = (s_i + s_j) / R - theta and h = r - R + R f(omega):

    grad_d h      = n - (R f' / r) t,                     dh/ds_i = dh/ds_j = f'
    grad_dd h     = (1 + R f'' / r) t t^T / r + (R f' / r^2)(n t^T + t n^T)
    d2h/dd ds_i   = d2h/dd ds_j = -(f'' / r) t
    d2h/ds_a ds_b = f'' / R          (a, b in {i, j})

from d(theta)/dd = t / r and d2(theta)/dd2 = -(n t^T + t n^T) / r^2; x_j enters through
+d and x_i through -d.  With v(h) = h^2 / 2 (h < 0) the pair's 6 x 6 block of the Hessian
of V is d2v = grad h grad h^T + h d2h (``hessian``).

Rattlers (``analysis.find_rattlers``) take their contacts with them: V_net is the sum over the
contacts between non-rattlers only, so a rattler that keeps a tiny overlap with the network
(h ~ -1e-13 after a minimisation) does not pin a network particle to a fixed point.  Modes
and moduli are those of V_net on the non-rattlers' coordinates, which are the modes and
moduli of the configuration with its rattlers deleted.

Elastic moduli (``moduli``): the box is deformed by exp(gamma E) at fixed reduced
coordinates, so every pair vector moves affinely, d(gamma) = exp(gamma E) d, while the s_i
stay fixed (theta_ij turns under a shear, not under a dilation).  Per contact

    dh/dgamma        = grad_d h . E d
    d2h/dgamma2      = (E d)^T grad_dd h (E d) + grad_d h . E^2 d
    d2h/dd dgamma    = grad_dd h E d + E^T grad_d h,     d2h/ds dgamma = -(f''/r) t . E d

and dV/dgamma = sum_c h dh/dgamma, d2V/dgamma2 relaxed = sum_c [(dh/dgamma)^2 + h d2h/dgamma2] - Xi^T H^+ Xi, with
Xi = d2V/dq dgamma = -dF/dgamma.  E = I (dilation, gamma = ln lambda, A = A_0 e^{2 gamma}),
E = [[0, 1], [0, 0]] (simple shear), E = diag(1, -1) (pure shear); then

    B = (d2V/dgamma2) / (4 A) + p = -dp / d ln A,
    G_simple = (d2V/dgamma2) / A = d sigma_xy / dgamma,
    G_pure = (d2V/dgamma2) / (4 A) = d(sigma_xx - sigma_yy) / dgamma / 4,

with sigma_ab = (1/A) sum_c h (grad_d h)_a d_b the virial stress (p = -tr sigma / 2
= -(dV/dgamma at E = I) / (2 A), the network's pressure).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from . import kernels
from .analysis import analyse, equilibrium_matrix
from .model import Configuration, check_box, coincident, coincident_error
from .models import require
from .neighbours import PairList
from .surfaces import Surface, n_coordinates

DENSE_LIMIT = 4000          # dense eigensolver up to this many coordinates
DENSE_RANK_LIMIT = 1000     # dense rank while the equilibrium matrix's shorter side is this short
ZERO_MODE_TOL = 1e-9        # |lambda| below this times lambda_max counts as a zero mode
RANK_TOL = 1e-12            # eigenvalues of A A^T below this times its norm count as zero (sparse)
STRAINS = {"dilation": np.eye(2), "simple": np.array([[0.0, 1.0], [0.0, 0.0]]),
           "pure": np.diag([1.0, -1.0])}


@nb.njit(cache=True, inline="always")
def _profile(omega, params):
    """(f, f', f'') of the profile at omega: the one call into the engine's profile code."""
    return kernels.profile(omega, params)


@nb.njit(cache=True, inline="always")
def _pair(i, j, pos, arc, rad, L, params, rough, out):
    """Derivatives of h for the pair (i, j); returns h (only h < 0 fills ``out``).

    ``out`` (13,): d_x, d_y, (grad_d h)_x, (grad_d h)_y, f', grad_dd h (xx, xy, yy),
    (d2h/dd ds)_x, _y, f'' / R, r, R.  On smooth surfaces (``rough`` False) f = f' = f'' = 0.
    """
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dx -= L * np.rint(dx / L)
    dy -= L * np.rint(dy / L)
    R = rad[i] + rad[j]
    r = math.sqrt(dx * dx + dy * dy)
    if r >= 2.0 * R:
        return math.inf
    f, fp, fpp = 0.0, 0.0, 0.0
    if rough:
        f, fp, fpp = _profile((arc[i] + arc[j]) / R - math.atan2(dy, dx), params)
    h = r - R + R * f
    if h >= 0.0:
        return h
    nx, ny = dx / r, dy / r
    tx, ty = -ny, nx
    a = (1.0 + R * fpp / r) / r
    b = R * fp / (r * r)
    out[0], out[1] = dx, dy
    out[2], out[3] = nx - R * fp / r * tx, ny - R * fp / r * ty
    out[4] = fp
    out[5] = a * tx * tx + 2.0 * b * nx * tx
    out[6] = a * tx * ty + b * (nx * ty + tx * ny)
    out[7] = a * ty * ty + 2.0 * b * ny * ty
    out[8], out[9] = -fpp / r * tx, -fpp / r * ty
    out[10] = fpp / R
    out[11], out[12] = r, R
    return h


@nb.njit(cache=True, inline="always")
def _h_derivatives(p, g, H):
    """grad h (6,) and d2h (6, 6) in (x_i, y_i, s_i, x_j, y_j, s_j) from ``_pair``'s ``p``."""
    sign = (-1.0, -1.0, 0.0, 1.0, 1.0, 0.0)
    comp = (0, 1, 2, 0, 1, 2)
    dd = ((p[5], p[6]), (p[6], p[7]))
    for a in range(6):
        g[a] = sign[a] * p[2 + comp[a]] if comp[a] < 2 else p[4]
    for a in range(6):
        for b in range(6):
            ca, cb = comp[a], comp[b]
            if ca < 2 and cb < 2:
                H[a, b] = sign[a] * sign[b] * dd[ca][cb]
            elif ca < 2:
                H[a, b] = sign[a] * p[8 + ca]
            elif cb < 2:
                H[a, b] = sign[b] * p[8 + cb]
            else:
                H[a, b] = p[10]


@nb.njit(cache=True)
def _hessian_blocks(pos, arc, rad, L, pairs, npairs, params, rough, network, ci, cj, diag,
                    off):
    """3 x 3 blocks of d2V = grad h grad h^T + h d2h summed over the contacts (h < 0) with
    both particles in ``network`` (bool, N): ``diag[i]`` sums the (i, i) blocks of i's
    contacts, ``off[c]`` is the (i, j) block of contact c = (ci[c], cj[c]).
    Returns the number of contacts."""
    p = np.zeros(13)
    g = np.zeros(6)
    H = np.zeros((6, 6))
    diag[:, :, :] = 0.0
    m = 0
    for k in range(npairs):
        i, j = pairs[k, 0], pairs[k, 1]
        if not (network[i] and network[j]):
            continue
        h = _pair(i, j, pos, arc, rad, L, params, rough, p)
        if h >= 0.0:
            continue
        _h_derivatives(p, g, H)
        ci[m], cj[m] = i, j
        for a in range(3):
            for b in range(3):
                diag[i, a, b] += g[a] * g[b] + h * H[a, b]
                diag[j, a, b] += g[3 + a] * g[3 + b] + h * H[3 + a, 3 + b]
                off[m, a, b] = g[a] * g[3 + b] + h * H[a, 3 + b]
        m += 1
    return m


@nb.njit(cache=True)
def _csr_arrays(ci, cj, diag, off, m, data, indices, indptr):
    """CSR arrays of the 3N x 3N Hessian from the diagonal and contact blocks.

    Block row i holds n_i = 1 + (contacts of i) blocks, the diagonal one first; its row
    3 i + a starts at 9 start_i + 3 a n_i (start_i = sum of n_k over k < i), so a counting
    sort over the block rows places every entry: linear in N + contacts."""
    N = diag.shape[0]
    count = np.ones(N, np.int64)
    for c in range(m):
        count[ci[c]] += 1
        count[cj[c]] += 1
    start = np.zeros(N + 1, np.int64)
    for i in range(N):
        start[i + 1] = start[i] + count[i]
    for i in range(N):
        for a in range(3):
            indptr[3 * i + a] = 9 * start[i] + 3 * a * count[i]
    indptr[3 * N] = 9 * start[N]
    fill = start[:N].copy()
    for i in range(N):
        _put_block(i, i, diag[i], False, fill, start, count, data, indices)
    for c in range(m):
        _put_block(ci[c], cj[c], off[c], False, fill, start, count, data, indices)
        _put_block(cj[c], ci[c], off[c], True, fill, start, count, data, indices)


@nb.njit(cache=True, inline="always")
def _put_block(i, j, block, transpose, fill, start, count, data, indices):
    """Write the 3 x 3 ``block`` (or its transpose) at block row i, block column j."""
    b = fill[i] - start[i]
    for a in range(3):
        base = 9 * start[i] + 3 * a * count[i] + 3 * b
        for c in range(3):
            data[base + c] = block[c, a] if transpose else block[a, c]
            indices[base + c] = 3 * j + c
    fill[i] += 1


@nb.njit(cache=True)
def _strain_entries(pos, arc, rad, L, pairs, npairs, params, rough, network, E, xi):
    """(dV/dgamma, affine d2V/dgamma2) (returned) and Xi = d2V/dq dgamma (``xi``, N x 3)
    for the deformation exp(gamma E), summed over the contacts with both particles in
    ``network`` (bool, N); see the module docstring."""
    p = np.zeros(13)
    xi[:, :] = 0.0
    first, total = 0.0, 0.0
    for k in range(npairs):
        i, j = pairs[k, 0], pairs[k, 1]
        if not (network[i] and network[j]):
            continue
        h = _pair(i, j, pos, arc, rad, L, params, rough, p)
        if h >= 0.0:
            continue
        dx, dy, gx, gy = p[0], p[1], p[2], p[3]
        ex, ey = E[0, 0] * dx + E[0, 1] * dy, E[1, 0] * dx + E[1, 1] * dy       # E d
        e2x, e2y = E[0, 0] * ex + E[0, 1] * ey, E[1, 0] * ex + E[1, 1] * ey     # E^2 d
        dh = gx * ex + gy * ey
        d2h = (ex * (p[5] * ex + p[6] * ey) + ey * (p[6] * ex + p[7] * ey)
               + gx * e2x + gy * e2y)
        first += h * dh
        total += dh * dh + h * d2h
        # d2h / dd dgamma = grad_dd h E d + E^T grad_d h; d2h / ds dgamma = (d2h/dd ds) . E d
        mx = p[5] * ex + p[6] * ey + E[0, 0] * gx + E[1, 0] * gy
        my = p[6] * ex + p[7] * ey + E[0, 1] * gx + E[1, 1] * gy
        ms = p[8] * ex + p[9] * ey
        xi[j, 0] += gx * dh + h * mx
        xi[j, 1] += gy * dh + h * my
        xi[i, 0] -= gx * dh + h * mx
        xi[i, 1] -= gy * dh + h * my
        xi[i, 2] += p[4] * dh + h * ms
        xi[j, 2] += p[4] * dh + h * ms
    return first, total


def _pairs(config: Configuration, surface: Surface):
    """(wrapped positions, pair array, count): every pair that can touch (cell lists).

    Refuses a model without mechanics (``models.require``: ModelError) and two particles
    at the same centre, whose pair has no direction (ValueError naming them)."""
    require(surface, "mechanics")
    if coincident(config.positions, config.box_length):
        raise coincident_error(config.positions, config.box_length)
    reach = check_box(config, surface)
    pos = np.array(config.positions)
    plist = PairList(config.N, reach, skin=0.0, angles=False)
    plist.build(pos, config.radii, config.box_length)
    return pos, plist.pairs, plist.count


def _kernel_args(config: Configuration, surface: Surface, rattler=None) -> tuple:
    """The kernels' leading arguments, up to ``network`` (the non-rattlers; all particles
    when ``rattler`` is None)."""
    pos, pairs, count = _pairs(config, surface)
    arc = np.ascontiguousarray(config.radii * config.angles)
    network = (np.ones(config.N, np.bool_) if rattler is None
               else np.ascontiguousarray(~np.asarray(rattler, np.bool_)))
    return (pos, arc, np.ascontiguousarray(config.radii), config.box_length, pairs, count,
            surface.params, not surface.smooth, network)


def hessian(config: Configuration, surface: Surface,
            rattler: np.ndarray | None = None) -> scipy.sparse.csr_matrix:
    """The exact Hessian d2V/dq2 (3N x 3N, CSR) in q = (x_0, y_0, s_0, x_1, ...), s_i = R_i u_i.

    Contacts (h < 0) only; each adds the block grad h grad h^T + h d2h (module docstring).
    With the mask ``rattler`` (N,) the contacts that touch a rattler are left out: the
    Hessian of V_net, whose rattler rows and columns are zero.  On smooth surfaces (mu = 0)
    the s rows and columns are zero.  Assembled as 3 x 3 blocks in compiled code
    (``_hessian_blocks``, ``_csr_arrays``), linear in N.
    """
    args = _kernel_args(config, surface, rattler)
    N, npairs = config.N, args[5]
    ci, cj = np.empty(npairs, np.int64), np.empty(npairs, np.int64)
    diag, off = np.empty((N, 3, 3)), np.empty((npairs, 3, 3))
    m = _hessian_blocks(*args, ci, cj, diag, off)
    nnz = 9 * (N + 2 * m)
    data, indices = np.empty(nnz), np.empty(nnz, np.int64)
    indptr = np.empty(3 * N + 1, np.int64)
    _csr_arrays(ci, cj, diag, off, m, data, indices, indptr)
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=(3 * N, 3 * N))


def mechanical_coordinates(surface: Surface, rattler: np.ndarray) -> np.ndarray:
    """Indices into q of the coordinates that carry the mechanics: the non-rattlers'
    x, y and (for mu > 0) s."""
    per = n_coordinates(surface)
    keep = np.flatnonzero(~np.asarray(rattler))
    return (3 * keep[:, None] + np.arange(per)[None, :]).ravel()


def translations(coords: np.ndarray) -> np.ndarray:
    """Orthonormal global translations (len(coords) x 2) on the coordinates ``coords``."""
    T = np.zeros((len(coords), 2))
    for a in range(2):
        T[coords % 3 == a, a] = 1.0
    return T / np.linalg.norm(T, axis=0)


@dataclass(frozen=True, eq=False)
class Modes:
    """Vibrational modes of the non-rattlers.

    eigenvalues   -- (M,) ascending (all of them when dense, the lowest k otherwise)
    vectors       -- (len(coords), M) orthonormal eigenvectors
    coords        -- indices into q = (x_0, y_0, s_0, ...) of the rows of ``vectors``
    n_zero        -- eigenvalues with |lambda| < ZERO_MODE_TOL lambda_scale
    n_translation -- how many of the zero modes the two global translations span (2)
    counting      -- the counting argument: dof - 2 - rank A (A the equilibrium matrix;
                     dof = 2 N' at mu = 0, 3 N' otherwise), the predicted non-trivial zero modes
    self_stress   -- states of self-stress, columns of A - rank A
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    coords: np.ndarray
    n_zero: int
    n_translation: int
    counting: int
    self_stress: int

    @property
    def n_floppy(self) -> int:
        """Zero modes besides the global translations."""
        return self.n_zero - self.n_translation


def _spectrum(H: scipy.sparse.csr_matrix, k: int | None):
    n = H.shape[0]
    if k is None or n <= DENSE_LIMIT:
        w, v = scipy.linalg.eigh(H.toarray())
        return w, v, float(np.abs(w).max())
    scale = float(scipy.sparse.linalg.norm(H, 1))
    w, v = scipy.sparse.linalg.eigsh(H.tocsc(), k=k, sigma=-1e-7 * scale, which="LM")
    order = np.argsort(w)
    return w[order], v[:, order], scale


def rank(A: scipy.sparse.spmatrix) -> int:
    """Rank of the sparse matrix A (m x n): dense ``numpy.linalg.matrix_rank`` while
    min(m, n) <= DENSE_RANK_LIMIT, otherwise from the Gram matrix of the shorter side,

        rank A = m' - z,   z = dim null(M),   M = A A^T (m' = m <= n) or A^T A (m' = n < m),

    whose nullity z (the floppy modes and translations, or the states of self-stress) is
    small; z counts the eigenvalues lambda < RANK_TOL ||M||_1 (singular values of A below
    sqrt(RANK_TOL) ||A||), found by shift-invert Lanczos (``eigsh``) at sigma =
    -1e-7 ||M||_1, k doubled until the k-th lowest is no longer zero.  Rows and columns of
    zeros are dropped first (the torque rows at mu = 0)."""
    A = scipy.sparse.csr_matrix(A)
    A.eliminate_zeros()
    A = scipy.sparse.csc_matrix(A[np.diff(A.indptr) > 0])
    A = A[:, np.diff(A.indptr) > 0]
    if min(A.shape) <= DENSE_RANK_LIMIT:
        return int(np.linalg.matrix_rank(A.toarray()))
    M = (A @ A.T if A.shape[0] <= A.shape[1] else A.T @ A).tocsc()
    n = M.shape[0]
    scale = float(scipy.sparse.linalg.norm(M, 1))
    k = 16
    while True:
        k = min(k, n - 1)
        w = scipy.sparse.linalg.eigsh(M, k=k, sigma=-1e-7 * scale, which="LM",
                                      return_eigenvectors=False)
        z = int(np.sum(w < RANK_TOL * scale))
        if z < k or k == n - 1:
            return n - z
        k *= 2


def modes(config: Configuration, surface: Surface, analysis=None,
          k: int | None = None) -> Modes:
    """Eigenmodes of the Hessian restricted to the non-rattlers (``mechanical_coordinates``).

    Dense (all modes) up to DENSE_LIMIT coordinates or with ``k`` None; otherwise the lowest
    ``k`` by shift-invert Lanczos (``eigsh``).  The counting uses the rank of the sparse
    equilibrium matrix (``rank``).  ``analysis`` defaults to ``analyse``.
    """
    analysis = analysis or analyse(config, surface)
    if analysis.rattler.all():
        raise ValueError("packing must have non-rattlers (every particle is a rattler)")
    coords = mechanical_coordinates(surface, analysis.rattler)
    H = hessian(config, surface, analysis.rattler)[coords][:, coords]
    w, v, scale = _spectrum(H, k)
    zero = np.abs(w) < ZERO_MODE_TOL * scale
    T = translations(coords)
    overlap = np.linalg.svd(T.T @ v[:, zero], compute_uv=False) if zero.any() else np.zeros(0)
    A, _ = equilibrium_matrix(config, surface, analysis, sparse=True)
    r = rank(A)
    return Modes(w, v, coords, int(zero.sum()), int(np.sum(overlap > 1 - 1e-6)),
                 len(coords) - 2 - r, A.shape[1] - r)


@dataclass(frozen=True)
class Moduli:
    """Zero-temperature linear-response moduli (per unit area) and their affine parts.

    bulk = -dp/d ln A, shear_simple = d sigma_xy/dgamma, shear_pure = d(sigma_xx -
    sigma_yy)/dgamma / 4 (module docstring); ``*_affine`` without the non-affine relaxation;
    ``pressure`` the virial pressure of the network (contacts between non-rattlers).
    """

    bulk: float
    shear_simple: float
    shear_pure: float
    bulk_affine: float
    shear_simple_affine: float
    shear_pure_affine: float
    pressure: float

    @property
    def shear(self) -> float:
        """Mean of the two shear moduli."""
        return 0.5 * (self.shear_simple + self.shear_pure)


def _relaxed_solver(H: scipy.sparse.csr_matrix, coords: np.ndarray):
    """A function Xi -> Xi^T H^+ Xi on ``coords`` (Xi orthogonal to the translations).

    Sparse LU with the first particle's x and y held fixed (which removes the translations);
    if that system is singular (other zero modes), the dense pseudo-inverse."""
    Hc = H[coords][:, coords].tocsc()
    free = np.arange(2, len(coords))
    try:
        lu = scipy.sparse.linalg.splu(Hc[free][:, free])
        probe = lu.solve(np.ones(len(free)))
        if not np.all(np.isfinite(probe)):
            raise RuntimeError("singular")
        return lambda xi: float(xi[free] @ lu.solve(xi[free]))
    except RuntimeError:
        w, v = scipy.linalg.eigh(Hc.toarray())
        keep = np.abs(w) > ZERO_MODE_TOL * np.abs(w).max()
        return lambda xi: float(np.sum((v[:, keep].T @ xi) ** 2 / w[keep]))


def moduli_of(config: Configuration, surface: Surface, analysis) -> Moduli:
    """B, G_simple, G_pure of a force-balanced configuration; ``analysis`` (``analyse``)
    gives the rattlers, which are excluded with their contacts (V_net, module docstring).
    The pressure p is that of the network, -(dV_net/dgamma at E = I) / (2 A)."""
    if analysis.rattler.all():
        raise ValueError("packing must have non-rattlers (every particle is a rattler)")
    args = _kernel_args(config, surface, analysis.rattler)
    coords = mechanical_coordinates(surface, analysis.rattler)
    solve = _relaxed_solver(hessian(config, surface, analysis.rattler), coords)
    A = config.box_length**2
    xi = np.zeros((config.N, 3))
    out = {}
    for name, E in STRAINS.items():
        first, affine = _strain_entries(*args, np.ascontiguousarray(E), xi)
        out[name] = (affine, affine - solve(xi.ravel()[coords]), first)
    p = -out["dilation"][2] / (2 * A)
    return Moduli(out["dilation"][1] / (4 * A) + p, out["simple"][1] / A,
                  out["pure"][1] / (4 * A), out["dilation"][0] / (4 * A) + p,
                  out["simple"][0] / A, out["pure"][0] / (4 * A), p)


def moduli(packing) -> Moduli:
    """Moduli of a packing (anything with ``config``, ``surface`` and ``analysis``)."""
    if packing.analysis is None:
        raise ValueError("packing must be jammed (got a failed packing)")
    return moduli_of(packing.config, packing.surface, packing.analysis)
