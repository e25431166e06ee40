"""Conversions between field representations, named as Directional names them.

All vectors are complex numbers in the local basis of their tangent space:

- raw: (n, N) complex128, N vectors per space in counter-clockwise order;
- power: (n,) complex128, ``u ** N`` for an N-RoSy ``{u e^(2 pi i k / N)}``;
- PolyVector: (n, N) complex128 coefficients ``a_0 .. a_(N-1)`` of the monic polynomial
  ``z^N + a_(N-1) z^(N-1) + ... + a_0`` whose roots are the N vectors.

Example: power and raw representations convert into each other

>>> import numpy as np
>>> import core
>>> raw = np.exp(1j * (0.3 + np.arange(4) * np.pi / 2))[None, :]
>>> bool(np.allclose(core.power_to_raw(core.raw_to_power(raw), 4), raw))
True
>>> bool(np.allclose(core.polyvector_to_raw(core.raw_to_polyvector(raw)), raw))
True
"""

import numpy as np

from ._trees import spanning_forest, sum_to_root


def power_to_raw(power, N, normalize=False):
    """Roots of a power field, counter-clockwise.

    The first vector has angle ``arg(power) / N``.

    Parameters
    ----------
    power : (n,) complex128
    N : int
    normalize : bool
        Unit-length vectors; otherwise of length ``|power| ** (1 / N)``.

    Returns
    -------
    (n, N) complex128
    """
    power = np.asarray(power, dtype=np.complex128)
    length = np.ones(power.shape) if normalize else np.abs(power) ** (1.0 / N)
    angle = np.angle(power)[:, None] / N + 2 * np.pi * np.arange(N)[None, :] / N
    return length[:, None] * np.exp(1j * angle)


def raw_to_power(raw):
    """Power representation of a raw field: the mean of ``u_k ** N`` (exact for an N-RoSy).

    Parameters
    ----------
    raw : (n, N) complex128

    Returns
    -------
    (n,) complex128
    """
    raw = np.asarray(raw, dtype=np.complex128)
    return np.mean(raw ** raw.shape[1], axis=1)


def raw_to_polyvector(raw):
    """Coefficients of ``prod_k (z - u_k)``.

    Parameters
    ----------
    raw : (n, N) complex128

    Returns
    -------
    (n, N) complex128
        ``a_0 .. a_(N-1)``.
    """
    raw = np.asarray(raw, dtype=np.complex128)
    n, N = raw.shape
    poly = np.zeros((n, N + 1), dtype=np.complex128)  # poly[:, j] is the z^j coefficient
    poly[:, 0] = 1.0
    for k in range(N):
        shifted = np.zeros_like(poly)
        shifted[:, 1:] = poly[:, :-1]
        poly = shifted - raw[:, k : k + 1] * poly
    return poly[:, :N]


def polyvector_to_raw(polyvector, normalize=False):
    """Roots of every monic polynomial, in counter-clockwise order.

    Roots are the eigenvalues of the companion matrices, refined by two Newton steps, and
    sorted by angle starting from the root of smallest angle in [0, 2 pi).

    Parameters
    ----------
    polyvector : (n, N) complex128
        Coefficients ``a_0 .. a_(N-1)``.
    normalize : bool
        Unit-length roots.

    Returns
    -------
    (n, N) complex128
    """
    a = np.asarray(polyvector, dtype=np.complex128)
    n, N = a.shape
    if N == 1:
        roots = -a
    else:
        companion = np.zeros((n, N, N), dtype=np.complex128)
        companion[:, 1:, :-1] = np.eye(N - 1)
        companion[:, :, -1] = -a
        roots = np.linalg.eigvals(companion)
        full = np.concatenate([a, np.ones((n, 1))], axis=1)
        for _ in range(2):
            p = np.zeros_like(roots)
            dp = np.zeros_like(roots)
            for j in range(N, -1, -1):
                dp = dp * roots + p
                p = p * roots + full[:, j : j + 1]
            step = np.divide(p, dp, out=np.zeros_like(p), where=np.abs(dp) > 1e-300)
            roots = roots - step
    order = np.argsort(np.mod(np.angle(roots), 2 * np.pi), axis=1, kind="stable")
    roots = np.take_along_axis(roots, order, axis=1)
    if normalize:
        length = np.abs(roots)
        roots = np.divide(roots, length, out=np.zeros_like(roots), where=length > 0)
    return roots


def rotation_to_raw(bundle, rotation_angles, N, start_spaces=None, start_vector=1.0 + 0j):
    """Integrate rotation angles (deviation from parallel transport) into an N-RoSy.

    Parameters
    ----------
    bundle : TangentBundle
    rotation_angles : (nA,) float64
        ``z_g = connection * exp(i angle) * z_f`` across every adjacency f -> g.
    N : int
    start_spaces : (k,) int64, optional
        Spaces where integration starts (one per component is used); by default the
        smallest space of every component.
    start_vector : complex
        The first vector at the start spaces.

    Returns
    -------
    (n_spaces, N) complex128, unit vectors. Where the angles are not those of a trivial
    connection (non-zero holonomy around some cycle) the result depends on the spanning
    tree used.
    """
    parent, parent_edge = spanning_forest(bundle.n_spaces, bundle.adjacency, start_spaces)
    step = np.angle(bundle.connection) + np.asarray(rotation_angles, dtype=np.float64)
    child = np.flatnonzero(parent >= 0)
    e = parent_edge[child]
    forward = bundle.adjacency[e, 1] == child
    increment = np.zeros(bundle.n_spaces)
    increment[child] = np.where(forward, step[e], -step[e])
    angle = sum_to_root(parent, increment) + np.angle(start_vector)
    return np.exp(1j * (angle[:, None] + 2 * np.pi * np.arange(N)[None, :] / N))
