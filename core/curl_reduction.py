"""Curl reduction of N-directional fields toward integrable ones (after Diamanti, Vaxman,
Panozzo and Sorkine 2015, "Integrable PolyVector fields").

**PolyCurl** does not need a matching: across an inner edge with unit direction e, the
polynomials ``prod_k (x - <u_k, e>)`` of the two faces have equal coefficients exactly
when some matching makes every curl ``<u_g[m(k)] - u_f[k], e>`` zero. Its size on an edge
is the norm of the difference of those coefficients.

The reduction itself is a proximal least-squares iteration on the raw vectors. Each step
takes the curl matching of the current field and minimises

    sum_a w_a sum_k <u_g[m(k)] - u_f[k], e>^2                      (curl)
  + smoothness_t * sum_a w_a sum_k |u_g[m(k)] - c_a u_f[k]|^2       (smoothness)
  + proximity * sum_f m_f |u_f - u_f^t|^2                           (stay near)

with the harmonic weights w_a, normalised masses m_f and a smoothness weight that decays
every step. A face whose new vectors would leave counter-clockwise order (or collapse)
moves only part of the way (halving, per face), and the field is rescaled to keep its
mean squared length, so the curl cannot shrink by the field shrinking. The factorization
is kept while the matching and the weights stay the same.

Example: curl reduction lowers the largest PolyCurl of bumpy's field

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> unit = core.CartesianField.from_raw(bundle, field.raw / np.abs(field.raw))
>>> reduced = core.reduce_curl(unit, iterations=5)
>>> bool(reduced.max_polycurl[-1] < reduced.max_polycurl[0])
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import FieldError
from .field import CartesianField
from .linear_solvers import factorize
from .matching import curl_matching, edge_components, principal_matching
from .representations import raw_to_polyvector


def polycurl(field):
    """PolyCurl size on every inner edge of a face-bundle field.

    The norm of the coefficient difference of ``prod_k (x - <u_k, e>)`` between the two
    faces, e the unit edge direction in each face's basis.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle

    Returns
    -------
    (nA,) float64
    """
    along_f, along_g = edge_components(field, "PolyCurl")
    length = np.abs(field.bundle.edge_coordinates()[0])[:, None]
    along_f, along_g = along_f / length, along_g / length
    return np.linalg.norm(raw_to_polyvector(along_g) - raw_to_polyvector(along_f), axis=1)


def _is_ccw(raw, min_gap, min_length):
    """(n,) bool: the N vectors wind once counter-clockwise, with angle gaps >= min_gap
    and lengths >= min_length."""
    angle = np.angle(raw)
    gaps = np.mod(np.diff(np.concatenate([angle, angle[:, :1]], axis=1), axis=1), 2 * np.pi)
    return (np.abs(gaps.sum(axis=1) - 2 * np.pi) < 1e-6) & (gaps.min(axis=1) >= min_gap) & (
        np.abs(raw).min(axis=1) >= min_length
    )


@dataclass(frozen=True, eq=False)
class CurlReduction:
    """Result of :func:`reduce_curl`.

    Attributes
    ----------
    field : CartesianField, raw, with its curl matching.
    max_polycurl : (iterations + 1,) float64, max PolyCurl of the start and after each step.
    """

    field: CartesianField
    max_polycurl: np.ndarray


class CurlReducer:
    """The curl-reduction iteration, one :meth:`step` at a time.

    Parameters
    ----------
    field : CartesianField on a face bundle, counter-clockwise and non-degenerate.
    hard_spaces : (h,) int64, constrained faces.
    hard_vectors : (h,) complex or (h, 3) float, optional
        Directions of the constraints: in its face, the vector closest to the direction
        is put on it and kept there (with its length), and the other vectors move.
        Without them, the constrained faces keep all their vectors as they are.
    smoothness : float, initial smoothness weight; multiplied by ``decay`` every step.
    proximity : float, weight of staying near the previous iterate.
    sign_symmetric : bool, default True for even N: vectors ``k`` and ``k + N/2`` stay
        opposite, and only the first N/2 are unknowns.
    """

    def __init__(self, field, hard_spaces=(), hard_vectors=None, smoothness=1e-2, decay=0.9, proximity=1e-2,
                 sign_symmetric=None):
        bundle = field.bundle
        if not bundle.has_cochain_complex:
            raise FieldError("Curl reduction needs a face-based tangent bundle.")
        N = field.N
        if sign_symmetric is None:
            sign_symmetric = N % 2 == 0
        if sign_symmetric and N % 2:
            raise FieldError("Sign symmetry needs an even N.")
        raw = field.raw.copy()
        length = np.abs(raw)
        if np.any(length == 0) or not np.all(np.isfinite(raw)):
            raise FieldError("Curl reduction needs a field without zero vectors.")
        H = N // 2 if sign_symmetric else N
        if sign_symmetric and not np.allclose(raw[:, H:], -raw[:, :H], atol=1e-9 * length.max()):
            raise FieldError("The field is not sign-symmetric (vector k + N/2 must be -vector k).")
        self.bundle, self.N, self.H, self.sign_symmetric = bundle, N, H, bool(sign_symmetric)
        self.raw = raw
        self.smoothness, self.decay, self.proximity = float(smoothness), float(decay), float(proximity)
        self._rms = np.sqrt(np.sum(bundle.masses[:, None] * length ** 2) / (N * bundle.masses.sum()))
        self._min_gap = 0.02 * 2 * np.pi / N
        bad = ~_is_ccw(raw, 0.0, 0.0)
        if np.any(bad):
            raise FieldError(f"{bad.sum()} faces do not have their vectors in counter-clockwise order.")
        spaces = np.asarray(hard_spaces, dtype=np.int64).ravel()
        kept = np.zeros((bundle.n_spaces, H), dtype=bool)
        if hard_vectors is None:
            kept[spaces] = True
        else:
            d = np.asarray(hard_vectors)
            d = bundle.to_intrinsic(spaces, d) if d.ndim == 2 else d.astype(np.complex128).ravel()
            if d.shape != spaces.shape or np.any(d == 0):
                raise FieldError("Give one non-zero direction per constrained face.")
            d = d / np.abs(d)
            u = raw[spaces, :H]
            cos = (u * np.conj(d)[:, None]).real / np.abs(u)
            k = np.argmax(np.abs(cos), axis=1)
            rows = np.arange(spaces.size)
            # the vector nearest the constraint is put exactly on it and kept
            self.raw[spaces, k] = np.sign(cos[rows, k]) * d * np.abs(u[rows, k])
            if sign_symmetric:
                self.raw[spaces, k + H] = -self.raw[spaces, k]
            kept[spaces, k] = True
        self.kept = kept.ravel()
        self._reduction = self._reduction_matrix(self.kept)
        self._key, self._lu = None, None

    def _reduction_matrix(self, kept):
        """(2 n H, n_unknowns) sparse map from the unknowns to the coordinates of the
        vectors that move (two per vector); ``kept`` (n H,) bool marks those that stay."""
        moving = np.flatnonzero(~kept)
        rows = np.r_[2 * moving, 2 * moving + 1]
        cols = np.r_[2 * np.arange(moving.size), 2 * np.arange(moving.size) + 1]
        return sp.coo_matrix((np.ones(rows.size), (rows, cols)),
                             shape=(2 * kept.size, 2 * moving.size)).tocsr()

    def _field(self):
        return CartesianField.from_raw(self.bundle, self.raw)

    def _system(self, matching):
        """Rows R (real) of curl and smoothness, on the unknowns ``2 (f H + k) + {0, 1}``."""
        bundle, N, H = self.bundle, self.N, self.H
        nA = len(bundle.adjacency)
        f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
        ef, eg = bundle.edge_coordinates()
        ef, eg = ef / np.abs(ef), eg / np.abs(eg)
        k = np.arange(H)
        j = (k[None, :] + matching[:, None]) % N
        sign = np.where(j < H, 1.0, -1.0) if self.sign_symmetric else np.ones(j.shape)
        j = j % H
        vf = (f[:, None] * H + k[None, :]).ravel()  # (nA H,) unknown vector of f
        vg = (g[:, None] * H + j).ravel()
        s = sign.ravel()
        w = np.sqrt(np.repeat(bundle.connection_weights, H))
        rows = np.arange(nA * H)
        efr, egr = np.repeat(ef, H), np.repeat(eg, H)
        # curl: s <u_g, e_g> - <u_f, e_f>
        curl = sp.coo_matrix(
            (np.r_[-w * efr.real, -w * efr.imag, w * s * egr.real, w * s * egr.imag],
             (np.tile(rows, 4), np.r_[2 * vf, 2 * vf + 1, 2 * vg, 2 * vg + 1])),
            shape=(nA * H, 2 * bundle.n_spaces * H),
        )
        # smoothness: s u_g - c u_f, real and imaginary rows
        c = np.repeat(bundle.connection, H)
        smooth = sp.coo_matrix(
            (np.r_[-w * c.real, w * c.imag, w * s, -w * c.imag, -w * c.real, w * s],
             (np.r_[rows, rows, rows, rows + nA * H, rows + nA * H, rows + nA * H],
              np.r_[2 * vf, 2 * vf + 1, 2 * vg, 2 * vf, 2 * vf + 1, 2 * vg + 1])),
            shape=(2 * nA * H, 2 * bundle.n_spaces * H),
        )
        return curl.tocsr(), smooth.tocsr()

    def step(self):
        """One reduction step; returns the new max PolyCurl."""
        bundle, H = self.bundle, self.H
        matching = principal_matching(self._field()).matching
        key = (matching.tobytes(), self.smoothness)
        if key != self._key:
            curl, smooth = self._system(matching)
            P = self._reduction
            A = (curl.T @ curl + self.smoothness * (smooth.T @ smooth)).tocsr()
            mass = np.repeat(bundle.masses / bundle.masses.mean(), 2 * H)
            self._reduced_mass = P.multiply(P).T @ mass  # P^T M P is diagonal
            self._A, self._mass = A, mass
            self._lu = factorize((P.T @ A @ P + sp.diags(self.proximity * self._reduced_mass)).tocsc())
            self._key = key
        P = self._reduction
        x = np.empty(2 * bundle.n_spaces * H)
        half = self.raw[:, :H].ravel()
        x[0::2], x[1::2] = half.real, half.imag
        fixed_part = np.where(np.repeat(self.kept, 2), x, 0.0)
        rhs = self.proximity * (P.T @ (self._mass * x)) - P.T @ (self._A @ fixed_part)
        new = P @ self._lu.solve(rhs) + fixed_part
        proposal = (new[0::2] + 1j * new[1::2]).reshape(-1, H)
        self.raw = self._accept(proposal)
        self.smoothness *= self.decay
        return float(polycurl(self._field()).max())

    def _accept(self, proposal):
        """Move every face toward its proposal as far as (up to halving) keeps it valid."""
        old = self.raw
        full = lambda half: np.concatenate([half, -half], axis=1) if self.sign_symmetric else half
        step = np.ones(self.bundle.n_spaces)
        result = old.copy()
        todo = np.arange(self.bundle.n_spaces)
        for _ in range(12):
            candidate = full(old[todo, : self.H] + step[todo, None] * (proposal[todo] - old[todo, : self.H]))
            ok = _is_ccw(candidate, self._min_gap, 0.05 * self._rms)
            result[todo[ok]] = candidate[ok]
            todo = todo[~ok]
            if todo.size == 0:
                break
            step[todo] *= 0.5
        kept = self.kept.reshape(-1, self.H)
        if self.sign_symmetric:
            kept = np.concatenate([kept, kept], axis=1)
        result[kept] = old[kept]
        # rescale the moving vectors so that the mean squared length stays as it started
        energy = self.bundle.masses[:, None] * np.abs(result) ** 2
        target = self._rms ** 2 * self.N * self.bundle.masses.sum() - energy[kept].sum()
        moving_energy = energy[~kept].sum()
        if target > 0 and moving_energy > 0:
            result[~kept] *= np.sqrt(target / moving_energy)
        return result


def reduce_curl(field, iterations=50, hard_spaces=(), hard_vectors=None, progress=None, **options):
    """Reduce the curl of a face-bundle field.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
    iterations : int
    hard_spaces : (k,) int64
        Faces whose vectors stay.
    hard_vectors : (k,) complex128 or (k, 3) float64, optional
        Their directions (see :class:`CurlReducer`).
    progress : callable(fraction, text), optional
        Called before every step; an exception it raises stops the iteration.
    **options
        Those of :class:`CurlReducer`.

    Returns
    -------
    CurlReduction
        Its field keeps every face's vectors in counter-clockwise order.
    """
    reducer = CurlReducer(field, hard_spaces, hard_vectors, **options)
    history = [float(polycurl(reducer._field()).max())]
    for i in range(int(iterations)):
        if progress is not None:
            progress(i / iterations, f"curl reduction, step {i + 1} of {iterations}")
        history.append(reducer.step())
    return CurlReduction(curl_matching(reducer._field()), np.asarray(history))
