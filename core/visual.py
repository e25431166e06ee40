"""Geometry and colours for showing fields, without any viewer: glyph meshes, colour maps,
and Directional's singularity palette.

Example: colours for a 4-field's vectors and for singularities

>>> import numpy as np
>>> import core
>>> core.direction_colors(4).shape, core.singularity_colors(np.array([-1, 1]), 4).shape
((4, 3), (2, 3))
"""

import numpy as np

from .sampling import poisson_disk_select

# Colour maps as evenly spaced anchors, linearly interpolated.
_COLORMAPS = {
    "viridis": [
        (0.267, 0.005, 0.329), (0.283, 0.141, 0.458), (0.254, 0.265, 0.530),
        (0.207, 0.372, 0.553), (0.164, 0.471, 0.558), (0.128, 0.567, 0.551),
        (0.135, 0.659, 0.518), (0.267, 0.749, 0.441), (0.478, 0.821, 0.318),
        (0.741, 0.873, 0.150), (0.993, 0.906, 0.144),
    ],
    "coolwarm": [(0.230, 0.299, 0.754), (0.865, 0.865, 0.865), (0.706, 0.016, 0.150)],
    "heat": [(1.0, 1.0, 1.0), (1.0, 0.85, 0.2), (0.9, 0.25, 0.05), (0.45, 0.0, 0.0)],
}


def colormap_names():
    """The colour maps :func:`scalar_colors` knows.

    Returns
    -------
    tuple of str
    """
    return tuple(_COLORMAPS)


def scalar_colors(values, cmap="viridis", vmin=None, vmax=None):
    """Map scalars to RGB through a colour map.

    Parameters
    ----------
    values : (n,) float
    cmap : str
        One of :func:`colormap_names`.
    vmin, vmax : float, optional
        The range (default: the data's; for ``coolwarm`` made symmetric around 0).

    Returns
    -------
    (n, 3) float64 in [0, 1]
    """
    values = np.asarray(values, dtype=np.float64)
    anchors = np.asarray(_COLORMAPS[cmap])
    finite = values[np.isfinite(values)]
    lo = vmin if vmin is not None else (finite.min() if finite.size else 0.0)
    hi = vmax if vmax is not None else (finite.max() if finite.size else 1.0)
    if cmap == "coolwarm" and vmin is None and vmax is None:
        hi = max(abs(lo), abs(hi))
        lo = -hi
    t = np.clip((values - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)
    t = np.nan_to_num(t)
    x = t * (len(anchors) - 1)
    i = np.minimum(x.astype(np.int64), len(anchors) - 2)
    frac = (x - i)[:, None]
    return anchors[i] * (1 - frac) + anchors[i + 1] * frac


def singularity_colors(index_numerators, N):
    """Directional's singularity palette: index -1/N red, +1/N green; larger negative
    indices shift toward yellow, larger positive ones toward cyan; 0 is grey.

    Parameters
    ----------
    index_numerators : (k,) int64
    N : int

    Returns
    -------
    (k, 3) float64 RGB
    """
    k = np.asarray(index_numerators, dtype=np.int64)
    shift = np.clip((np.abs(k) - 1) / max(1, N - 1), 0.0, 1.0)
    rgb = np.full((k.size, 3), 0.5)
    neg, pos = k < 0, k > 0
    rgb[neg] = np.stack([np.ones(neg.sum()), shift[neg], np.zeros(neg.sum())], axis=1)
    rgb[pos] = np.stack([np.zeros(pos.sum()), np.ones(pos.sum()), shift[pos]], axis=1)
    return rgb


def direction_colors(N):
    """Distinct colours for the N vectors of a field (hues around the wheel).

    Parameters
    ----------
    N : int

    Returns
    -------
    (N, 3) float64 RGB in [0, 1]
    """
    h = np.arange(N) / max(N, 1)
    return _hsv_to_rgb(h, 0.75, 0.95)


def _hsv_to_rgb(h, s, v):
    """Vectorised HSV to RGB: h (n,) in [0, 1), scalar s and v. Returns (n, 3)."""
    k = (np.array([5.0, 3.0, 1.0])[None, :] + np.asarray(h)[:, None] * 6) % 6
    return v - v * s * np.clip(np.minimum(k, 4 - k), 0, 1)


def glyph_spaces(bundle, sparsity=1, seed=0):
    """Tangent spaces to draw glyphs on.

    Parameters
    ----------
    bundle : TangentBundle
    sparsity : float
        About one space in this many; all of them for ``sparsity <= 1``, else a
        Poisson-disk subset.
    seed : int

    Returns
    -------
    (k,) int64
    """
    if sparsity <= 1:
        return np.arange(bundle.n_spaces)
    mean_area = bundle.masses.mean()
    radius = np.sqrt(sparsity * mean_area * 2.0 / np.sqrt(3.0)) if mean_area > 0 else 0.0
    return np.sort(poisson_disk_select(bundle.sources, radius, seed))


def _glyph_directions(field, length, sparsity, seed):
    """Spaces drawn, and every drawn vector as an extrinsic unit direction.

    Returns (length, spaces (k N,) int64, vector index (k N,) int64, unit (k N,) complex).
    """
    bundle = field.bundle
    if length is None:
        mesh = bundle.mesh
        e = mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]]
        length = 0.8 * np.linalg.norm(e, axis=1).mean()
    spaces = glyph_spaces(bundle, sparsity, seed)
    raw = field.raw[spaces]
    mag = np.abs(raw)
    unit = np.divide(raw, mag, out=np.zeros_like(raw), where=mag > 0).ravel()
    N = field.N
    return length, np.repeat(spaces, N), np.tile(np.arange(N), len(spaces)), unit


def glyph_mesh(field, length=None, sparsity=1, kind="arrow", width=0.12, lift=0.02, seed=0):
    """Triangles drawing every vector of a field as an arrow or a thin segment.

    Parameters
    ----------
    field : CartesianField
    length : float, optional
        Glyph length; default the mean edge length times 0.8. Vectors are drawn at this
        length whatever their magnitude.
    sparsity : float
        Draw about one tangent space in ``sparsity`` (see :func:`glyph_spaces`).
    kind : {"arrow", "line"}
    width : float
        Shaft width as a fraction of the length.
    lift : float
        Offset along the normal, as a fraction of the length, to sit above the surface.
    seed : int
        Of the Poisson-disk subset.

    Returns
    -------
    V : (nGV, 3) float64
    F : (nGF, 3) int64
    face_space : (nGF,) int64
        Tangent space of every glyph triangle.
    face_vector : (nGF,) int64
        Vector index (0..N-1) of every glyph triangle.
    """
    bundle = field.bundle
    length, rep, vector, unit = _glyph_directions(field, length, sparsity, seed)
    d = bundle.to_extrinsic(rep, unit) * length
    side = bundle.to_extrinsic(rep, 1j * unit) * length
    base = bundle.sources[rep] + lift * length * bundle.normals[rep]
    if kind == "arrow":
        hw, head = 0.5 * width, 0.3
        pts = np.stack([
            base - hw * side, base + hw * side,
            base + (1 - head) * d + hw * side, base + (1 - head) * d - hw * side,
            base + (1 - head) * d - 2.5 * hw * side, base + (1 - head) * d + 2.5 * hw * side,
            base + d,
        ], axis=1)
        tris = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    elif kind == "line":
        hw = 0.5 * width * 0.5
        pts = np.stack([base - hw * side, base + hw * side, base + d + hw * side, base + d - hw * side], axis=1)
        tris = np.array([[0, 1, 2], [0, 2, 3]])
    else:
        raise ValueError(f"kind must be 'arrow' or 'line', not {kind!r}")
    n_glyphs, per = pts.shape[0], pts.shape[1]
    F = (np.arange(n_glyphs)[:, None, None] * per + tris[None]).reshape(-1, 3)
    return (
        pts.reshape(-1, 3),
        F.astype(np.int64),
        np.repeat(rep, len(tris)),
        np.repeat(vector, len(tris)),
    )


def line_segments(field, length=None, sparsity=1, seed=0):
    """A field's glyphs as line segments.

    Parameters
    ----------
    field : CartesianField
    length : float, optional
        Segment length (default 0.8 mean edge lengths).
    sparsity : float
    seed : int
        As for :func:`glyph_spaces`.

    Returns
    -------
    segments : (k N, 2, 3) float64
        Start and end points.
    spaces : (k N,) int64
    vectors : (k N,) int64
        The vector index of every segment.
    """
    length, rep, vector, unit = _glyph_directions(field, length, sparsity, seed)
    start = field.bundle.sources[rep]
    end = start + field.bundle.to_extrinsic(rep, unit) * length
    return np.stack([start, end], axis=1), rep, vector
