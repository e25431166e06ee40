"""Directional's field files: .rawfield, .sings, .matching, and libigl's .dmat.

Formats (as Directional writes them):

- ``.rawfield``: ``N nSpaces``, then one line per tangent space with the 3N
  extrinsic coordinates of its N vectors, each number followed by a space.
- ``.sings``: ``N nSings``, then ``element indexNumerator`` lines (index = numerator / N).
- ``.matching``: ``N nEdges nFaces``, then ``EF0 EF1 EV0 EV1 matching`` per edge and
  ``FE0 FE1 FE2`` per face.
- ``.dmat``: ``cols rows``, then the values column by column.

Numbers are tokenised with a regular expression, so a minus sign glued to the
previous number (as in some shipped files) still reads correctly.

Example: A ``.rawfield`` written at full precision reads back exactly

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> import os, tempfile
>>> path = os.path.join(tempfile.mkdtemp(), "bumpy.rawfield")
>>> core.write_raw_field(path, field.extrinsic(), precision=17)
>>> N, vectors = core.read_raw_field(path)
>>> N, bool(np.array_equal(vectors, field.extrinsic()))
(4, True)
"""

import re

import numpy as np

from .errors import FileFormatError

_INT = re.compile(r"-?\d+")
_FLOAT = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf)", re.I)


def _lines(path):
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        raise FileFormatError(f"{path}: cannot be read ({e.strerror}).") from None
    return [(i, line) for i, line in enumerate(text.splitlines(), 1) if line.strip()]


def _fail(path, line_no, message):
    raise FileFormatError(f"{path}, line {line_no}: {message}")


def _header(path, lines, names):
    if not lines:
        _fail(path, 1, f"the file is empty; expected a header '{' '.join(names)}'.")
    line_no, text = lines[0]
    values = _numbers(text, _INT)
    if values is None or len(values) < len(names) or any(int(v) < 0 for v in values[: len(names)]):
        _fail(path, line_no, f"expected a header '{' '.join(names)}' of whole numbers, got '{text.strip()}'.")
    return [int(v) for v in values[: len(names)]]


def _numbers(text, pattern):
    """The numbers of a line (they may touch: '10-1' is 10 and -1), or None if anything
    else is on it."""
    if pattern.sub(" ", text).strip():
        return None
    return pattern.findall(text)


def _rows(path, lines, count, width, pattern, dtype, what):
    if len(lines) < count:
        last = lines[-1][0] if lines else 1
        _fail(path, last, f"the header announces {count} {what} lines, the file has {len(lines)}.")
    out = np.empty((count, width), dtype=dtype)
    for k in range(count):
        line_no, text = lines[k]
        values = _numbers(text, pattern)
        if values is None or len(values) != width:
            _fail(path, line_no, f"expected {width} numbers in {what} line {k}, got '{text.strip()}'.")
        out[k] = [dtype(v) for v in values]
    return out


def _nothing_after(path, lines, used, header):
    """Fail on data lines beyond those the header announces."""
    if len(lines) > used:
        _fail(path, lines[used][0], f"more lines than the header '{header}' announces.")


def _format_float(precision):
    return "%g" if precision is None else f"%.{precision}g"


# ------------------------------------------------------------------ rawfield
def read_raw_field(path):
    """Read a ``.rawfield``.

    Parameters
    ----------
    path : str

    Returns
    -------
    N : int
    vectors : (nSpaces, N, 3) float64
        Extrinsic, counter-clockwise per space.
    """
    path = str(path)
    lines = _lines(path)
    N, n = _header(path, lines, ["N", "nSpaces"])
    if N < 1:
        _fail(path, lines[0][0], "N must be at least 1.")
    data = _rows(path, lines[1:], n, 3 * N, _FLOAT, float, "vector")
    _nothing_after(path, lines, 1 + n, "N nSpaces")
    bad = np.flatnonzero(~np.isfinite(data).all(axis=1))
    if bad.size:
        _fail(path, lines[1 + bad[0]][0], f"vector line {bad[0]} is not finite (NaN or infinite)"
              + (f"; so are {bad.size - 1} more." if bad.size > 1 else "."))
    return N, data.reshape(n, N, 3)


def write_raw_field(path, vectors, precision=None):
    """Write a ``.rawfield``.

    Parameters
    ----------
    path : str
    vectors : (nSpaces, N, 3) float
        Extrinsic.
    precision : int, optional
        None writes as Directional does (C++ stream default, 6 significant digits); an int
        gives that many significant digits (17 is exact).

    Returns
    -------
    None
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    n, N = vectors.shape[:2]
    fmt = _format_float(precision) + " "
    row_fmt = fmt * (3 * N)
    body = "\n".join(row_fmt % tuple(r) for r in vectors.reshape(n, 3 * N))
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"{N} {n}\n" + body + ("\n" if n else ""))


# ------------------------------------------------------------- singularities
def read_singularities(path):
    """Read a ``.sings``.

    Parameters
    ----------
    path : str

    Returns
    -------
    N : int
    elements : (k,) int64
        Mesh elements (vertices for face-based fields).
    index_numerators : (k,) int64
        Index = numerator / N.
    """
    path = str(path)
    lines = _lines(path)
    N, k = _header(path, lines, ["N", "nSingularities"])
    rows = _rows(path, lines[1:], k, 2, _INT, int, "singularity")
    _nothing_after(path, lines, 1 + k, "N nSingularities")
    return N, rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64)


def write_singularities(path, N, elements, index_numerators):
    """Write a ``.sings``: ``N k`` then ``element numerator`` lines.

    Parameters
    ----------
    path : str
    N : int
    elements : (k,) int64
    index_numerators : (k,) int64

    Returns
    -------
    None
    """
    elements = np.asarray(elements, dtype=np.int64).ravel()
    nums = np.asarray(index_numerators, dtype=np.int64).ravel()
    lines = [f"{int(N)} {elements.size}"] + [f"{e} {i}" for e, i in zip(elements, nums)]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


# ------------------------------------------------------------------ matching
def read_matching(path):
    """Read a ``.matching``.

    Parameters
    ----------
    path : str

    Returns
    -------
    N : int
    EF : (nE, 2) int64
    EV : (nE, 2) int64
    matching : (nE,) int64
    FE : (nF, 3) int64
    """
    path = str(path)
    lines = _lines(path)
    N, n_e, n_f = _header(path, lines, ["N", "nEdges", "nFaces"])
    edges = _rows(path, lines[1:], n_e, 5, _INT, int, "edge").astype(np.int64)
    faces = _rows(path, lines[1 + n_e:], n_f, 3, _INT, int, "face").astype(np.int64)
    _nothing_after(path, lines, 1 + n_e + n_f, "N nEdges nFaces")
    return N, edges[:, 0:2], edges[:, 2:4], edges[:, 4], faces


def write_matching(path, N, EF, EV, matching, FE):
    """Write a ``.matching`` from per-edge arrays.

    Parameters
    ----------
    path : str
    N : int
    EF : (nE, 2) int64
        Boundary edges have EF1 = -1.
    EV : (nE, 2) int64
    matching : (nE,) int64
    FE : (nF, 3) int64

    Returns
    -------
    None
    """
    EF, EV, FE = (np.asarray(a, dtype=np.int64) for a in (EF, EV, FE))
    matching = np.asarray(matching, dtype=np.int64)
    lines = [f"{int(N)} {len(EV)} {len(FE)}"]
    lines += [f"{a} {b} {c} {d} {m}" for (a, b), (c, d), m in zip(EF, EV, matching)]
    lines += [f"{a} {b} {c}" for a, b, c in FE]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


# ---------------------------------------------------------------------- dmat
def read_dmat(path):
    """Read an ASCII ``.dmat`` (``cols rows`` then values column-major).

    Parameters
    ----------
    path : str

    Returns
    -------
    (rows, cols) float64, or (rows,) for a single column
    """
    path = str(path)
    lines = _lines(path)
    cols, rows = _header(path, lines, ["cols", "rows"])
    values = []
    for line_no, text in lines[1:]:
        found = _FLOAT.findall(text)
        if not found:
            _fail(path, line_no, f"expected numbers, got '{text.strip()}'.")
        values.extend(float(v) for v in found)
    if len(values) != rows * cols:
        _fail(path, lines[-1][0], f"expected {rows * cols} values, found {len(values)}.")
    a = np.array(values).reshape(cols, rows).T
    return a[:, 0] if cols == 1 else a
