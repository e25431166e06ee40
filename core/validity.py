"""Whether polygons are a valid surface of an input mesh's shape, said in plain words.

A mesher's output is valid when its polygons make a manifold, consistently oriented
surface with, for every connected part of the input, exactly one part of the same Euler
characteristic and number of boundary loops, and when none of its vertices strays far
from the input. :func:`surface_problems` lists every way it is not.

Example: the four faces of a tetrahedron, one of them dropped, leave a hole

>>> import numpy as np
>>> import core
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
>>> F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
>>> core.surface_problems(core.TriMesh(V, F), V, F[:3])
['Euler characteristic 1 where the input has 2', '1 boundary loop where the input has no boundary loops']
"""

import numpy as np

from .errors import DegenerateFaceError, DirectionalError, NonManifoldError, OrientationError
from .mesh_io import PolygonMesh
from .surface_search import closest_faces_and_points
from .trimesh import TriMesh

FAR = 0.05  # of the input's bounding-box diagonal: farther from it, a vertex is lost


def _count(n, word):
    return f"no {word}s" if n == 0 else f"{n} {word if n == 1 else word + 's'}"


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
    if not len(faces):
        return ["it has no faces"]
    V = np.asarray(V, dtype=np.float64)
    try:
        result = TriMesh(V, PolygonMesh(V, faces).F)
    except DegenerateFaceError:
        return ["some of its polygons are degenerate (a corner twice, or all corners on one line)"]
    except OrientationError:
        return ["neighbouring polygons are oriented oppositely"]
    except NonManifoldError as error:
        return [f"it is not a manifold surface ({str(error).split(', e.g.')[0].split('. ')[0].rstrip('.')})"]
    except DirectionalError as error:
        return [f"it is not a surface ({str(error).split('. ')[0].rstrip('.')})"]
    problems = []
    used = np.flatnonzero(result.is_referenced)
    if vertex_face is None:
        vertex_face = np.zeros(len(V), dtype=np.int64)
        vertex_face[used], foot = closest_faces_and_points(mesh, V[used])
        distance = np.linalg.norm(V[used] - foot, axis=1).max()
        if distance > FAR * mesh.bounding_box_diagonal:
            problems.append(f"a vertex lies {distance / mesh.bounding_box_diagonal:.0%} of the input's size off "
                            "its surface")
    # every part of the result belongs to the input part most of its vertices lie on
    pairs = result.vertex_component[used] * mesh.n_components + mesh.face_component[vertex_face[used]]
    votes = np.bincount(pairs, minlength=result.n_components * mesh.n_components).reshape(result.n_components, -1)
    owner = np.argmax(votes, axis=1)
    parts = np.bincount(owner, minlength=mesh.n_components)
    chi = np.bincount(owner, result.component_euler_characteristics(), mesh.n_components).astype(np.int64)
    loops = np.bincount(owner, result.component_boundary_counts(), mesh.n_components).astype(np.int64)
    input_chi, input_loops = mesh.component_euler_characteristics(), mesh.component_boundary_counts()
    sizes = np.bincount(mesh.face_component, minlength=mesh.n_components)
    for c in range(mesh.n_components):
        name = f"part {c} of the input ({sizes[c]} triangles)"
        if parts[c] == 0:
            problems.append(f"{name} is missing")
            continue
        where = "" if mesh.n_components == 1 else f"{name}: "
        if parts[c] > 1:
            problems.append(f"{where}{parts[c]} separate parts where the input has one")
        if chi[c] != input_chi[c]:
            problems.append(f"{where}Euler characteristic {chi[c]} where the input has {input_chi[c]}")
        if loops[c] != input_loops[c]:
            problems.append(f"{where}{_count(loops[c], 'boundary loop')} where the input has "
                            f"{_count(input_loops[c], 'boundary loop')}")
    return problems
