"""Whether polygons are a valid surface of an input mesh's shape, said in plain words.

A mesher's output is valid when its polygons make a manifold, consistently oriented
surface with, for every connected part of the input, exactly one part of the same Euler
characteristic and number of boundary loops, and when none of its vertices strays far
from the input. :func:`surface_problems` lists every way it is not; :func:`check_surface`
also says which parts of the input are not met.

Example: the four faces of a tetrahedron, one of them dropped, leave a hole

>>> import numpy as np
>>> import core
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
>>> F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
>>> core.surface_problems(core.TriMesh(V, F), V, F[:3])
['Euler characteristic 1 where the input has 2', '1 boundary loop where the input has no boundary loops']
"""

from dataclasses import dataclass

import numpy as np

from .errors import DegenerateFaceError, DirectionalError, NonManifoldError, OrientationError
from .mesh_io import PolygonMesh
from .surface_search import closest_faces_and_points
from .trimesh import TriMesh

FAR = 0.05  # of the input's bounding-box diagonal: farther from it, a vertex is lost


def _count(n, word):
    return f"no {word}s" if n == 0 else f"{n} {word if n == 1 else word + 's'}"


@dataclass(frozen=True, eq=False)
class SurfaceCheck:
    """What :func:`check_surface` found.

    Attributes
    ----------
    problems : list of str
        Every way the polygons are not a valid surface of the input's shape; empty when
        they are.
    bad_parts : (b,) int64
        Parts of the input whose polygons are missing, differ from them or reach far off
        the input (every part when the polygons are no manifold surface at all).
    polygon_part : (len(faces),) int64
        The input part every polygon belongs to (-1 when the polygons are no manifold
        surface).
    """

    problems: list
    bad_parts: np.ndarray
    polygon_part: np.ndarray

    @property
    def valid(self):
        return not self.problems


def surface_problems(mesh, V, faces, vertex_face=None):
    """The ways polygons fail to be a valid surface of the input's shape.

    Parameters
    ----------
    mesh : TriMesh
        The input.
    V : (n, 3) float64
    faces : list of (k,) int64
        The polygons, oriented as the input.
    vertex_face : (n,) int64, optional
        The input face every vertex lies on, when known (then no vertex is sought on the
        input, nor its distance checked).

    Returns
    -------
    list of str
        Empty when the polygons are valid.
    """
    return check_surface(mesh, V, faces, vertex_face).problems


def check_surface(mesh, V, faces, vertex_face=None):
    """Polygons checked against their input part by part (see :func:`surface_problems`).

    Parameters
    ----------
    mesh : TriMesh
    V : (n, 3) float64
    faces : list of (k,) int64
    vertex_face : (n,) int64, optional
        As for :func:`surface_problems`.

    Returns
    -------
    SurfaceCheck
    """
    every_part = np.arange(mesh.n_components)

    def broken(problem):
        return SurfaceCheck([problem], every_part, np.full(len(faces), -1, dtype=np.int64))

    if not len(faces):
        return broken("it has no faces")
    V = np.asarray(V, dtype=np.float64)
    try:
        result = TriMesh(V, PolygonMesh(V, faces).F)
    except DegenerateFaceError:
        return broken("some of its polygons are degenerate (a corner twice, or all corners on one line)")
    except OrientationError:
        return broken("neighbouring polygons are oriented oppositely")
    except NonManifoldError as error:
        return broken(f"it is not a manifold surface ({str(error).split(', e.g.')[0].split('. ')[0].rstrip('.')})")
    except DirectionalError as error:
        return broken(f"it is not a surface ({str(error).split('. ')[0].rstrip('.')})")
    problems = []
    used = np.flatnonzero(result.is_referenced)
    far = np.zeros(len(V), dtype=bool)
    if vertex_face is None:
        vertex_face = np.zeros(len(V), dtype=np.int64)
        vertex_face[used], foot = closest_faces_and_points(mesh, V[used])
        distance = np.linalg.norm(V[used] - foot, axis=1)
        far[used] = distance > FAR * mesh.bounding_box_diagonal
        n_far = int(far.sum())
        if n_far:
            problems.append(f"{'1 vertex lies' if n_far == 1 else f'{n_far} vertices lie'} up to "
                            f"{distance.max() / mesh.bounding_box_diagonal:.0%} of the input's size off its surface")
    # every part of the result belongs to the input part most of its vertices lie on
    pairs = result.vertex_component[used] * mesh.n_components + mesh.face_component[vertex_face[used]]
    votes = np.bincount(pairs, minlength=result.n_components * mesh.n_components).reshape(result.n_components, -1)
    owner = np.argmax(votes, axis=1)
    parts = np.bincount(owner, minlength=mesh.n_components)
    chi = np.bincount(owner, result.component_euler_characteristics(), mesh.n_components).astype(np.int64)
    loops = np.bincount(owner, result.component_boundary_counts(), mesh.n_components).astype(np.int64)
    input_chi, input_loops = mesh.component_euler_characteristics(), mesh.component_boundary_counts()
    sizes = np.bincount(mesh.face_component, minlength=mesh.n_components)
    bad = []
    for c in range(mesh.n_components):
        name = f"part {c} of the input ({sizes[c]} triangles)"
        if parts[c] == 0:
            problems.append(f"{name} is missing")
            bad.append(c)
            continue
        where = "" if mesh.n_components == 1 else f"{name}: "
        before = len(problems)
        if parts[c] > 1:
            problems.append(f"{where}{parts[c]} separate parts where the input has one")
        if chi[c] != input_chi[c]:
            problems.append(f"{where}Euler characteristic {chi[c]} where the input has {input_chi[c]}")
        if loops[c] != input_loops[c]:
            problems.append(f"{where}{_count(loops[c], 'boundary loop')} where the input has "
                            f"{_count(input_loops[c], 'boundary loop')}")
        if len(problems) > before:
            bad.append(c)
    polygon_part = owner[result.face_component[np.r_[0, np.cumsum(_triangle_counts(faces))[:-1]]]]
    bad += [p for p in np.unique(polygon_part[[far[f].any() for f in faces]]) if p not in bad]
    return SurfaceCheck(problems, np.sort(np.array(bad, dtype=np.int64)), polygon_part)


def _triangle_counts(faces):
    return np.array([len(f) - 2 for f in faces], dtype=np.int64)
