"""Matching of fields across adjacencies, effort, and the indices of cycles."""

from dataclasses import replace

import numpy as np

from .errors import UnsupportedError


def _transported(field):
    bundle = field.bundle
    raw = field.raw
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    return raw[f] * bundle.connection[:, None], raw[g]


def _effort_for(uf, ug, matching):
    N = uf.shape[1]
    idx = (np.arange(N)[None, :] + matching[:, None]) % N
    return np.angle(np.take_along_axis(ug, idx, axis=1) * np.conj(uf)).sum(axis=1)


def effort_to_indices(bundle, effort, N):
    """Index numerators of every cycle: ``round((H @ effort + N * curvature) / 2 pi)``.

    effort : (nA,) float64. Returns (n_cycles,) int64.
    """
    total = bundle.cycles @ effort + N * bundle.cycle_curvature
    return np.rint(total / (2 * np.pi)).astype(np.int64)


def _with_matching(field, matching, effort):
    bundle = field.bundle
    indices = effort_to_indices(bundle, effort, field.N)
    local = indices[: bundle.n_local_cycles]
    singular = np.flatnonzero(local)
    return replace(
        field,
        matching=matching.astype(np.int64),
        effort=effort,
        cycle_indices=indices,
        sing_local_cycles=bundle.local_cycle_elements[singular],
        sing_indices=local[singular],
    )


def principal_matching(field):
    """Matching of least effort, and the singularities it implies.

    Across every adjacency, vector 0 is matched to the vector it reaches with the
    smallest rotation from its parallel transport; the matching is then shifted by whole
    turns so that the effort (the sum of the N rotation angles) lies in [-pi, pi].

    Returns a new :class:`CartesianField` (same representation) carrying ``matching``,
    ``effort``, ``cycle_indices`` and the singular local cycles. Local cycles of boundary
    vertices do not exist; the index of every boundary loop is in
    ``field.boundary_indices``, and the indices of local cycles and boundary loops add up
    to ``N * chi``.
    """
    uf, ug = _transported(field)
    N = field.N
    first = np.angle(ug * np.conj(uf[:, :1]))
    m0 = np.argmin(np.abs(first), axis=1)
    effort = _effort_for(uf, ug, m0)
    turns = np.rint(effort / (2 * np.pi)).astype(np.int64)
    del N
    return _with_matching(field, m0 - turns, effort - 2 * np.pi * turns)


def curl_matching(field):
    """Matching that minimises the curl across every inner edge (face bundles only).

    For each adjacency the cyclic shift m minimising
    ``sum_k <u_g[k + m] - u_f[k], e>^2`` is chosen (e the shared edge, written in each
    face's basis); effort and indices then follow from that matching as in
    :func:`principal_matching`.
    """
    bundle = field.bundle
    if not bundle.has_cochain_complex:
        raise UnsupportedError("curl_matching needs a face-based tangent bundle.")
    mesh = bundle.mesh
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    EV = mesh.EV[bundle.inner_edges]
    edge = mesh.V[EV[:, 1]] - mesh.V[EV[:, 0]]
    ef = bundle.to_intrinsic(f, edge)
    eg = bundle.to_intrinsic(g, edge)
    raw = field.raw
    N = field.N
    along_f = (raw[f] * np.conj(ef)[:, None]).real
    along_g = (raw[g] * np.conj(eg)[:, None]).real
    cost = np.stack(
        [np.sum((np.roll(along_g, -m, axis=1) - along_f) ** 2, axis=1) for m in range(N)], axis=1
    )
    matching = np.argmin(cost, axis=1)
    uf, ug = _transported(field)
    return _with_matching(field, matching, _effort_for(uf, ug, matching))


def curl(field):
    """(nA, N) float64 curl of every matched pair of vectors across every inner edge.

    Uses ``field.matching`` (principal matching if it has none).
    """
    bundle = field.bundle
    if not bundle.has_cochain_complex:
        raise UnsupportedError("curl needs a face-based tangent bundle.")
    if field.matching is None:
        field = principal_matching(field)
    mesh = bundle.mesh
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    EV = mesh.EV[bundle.inner_edges]
    edge = mesh.V[EV[:, 1]] - mesh.V[EV[:, 0]]
    raw = field.raw
    N = field.N
    idx = (np.arange(N)[None, :] + field.matching[:, None]) % N
    along_f = (raw[f] * np.conj(bundle.to_intrinsic(f, edge))[:, None]).real
    along_g = (np.take_along_axis(raw[g], idx, axis=1) * np.conj(bundle.to_intrinsic(g, edge))[:, None]).real
    return along_g - along_f
