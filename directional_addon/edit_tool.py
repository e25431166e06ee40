"""The Edit Field tool's logic, apart from Blender's event loop: rays and key presses in,
constraints of a :class:`core.FieldEditSession` and the field out. The modal operator
feeds it the mouse's rays; the tests feed it their own.

Rays are in the object's space. A click on the surface starts a constraint at the face
under it; dragging sets that face's direction to the drag's projection onto the face's
plane; without Shift the new constraint replaces the others, with Shift it is added;
Ctrl-click removes the constraint nearest to the click; ``toggle_hard`` makes the last
constraint soft, or hard again.

A field of prescribed singularities (a trivial connection) is edited by its
singularities instead: a click near one picks it up, and it follows the mouse from vertex
to vertex, the field solved again at each.
"""

import numpy as np


class FieldEditTool:
    """Constraints edited with rays on one mesh.

    Parameters
    ----------
    core : the core package
    mesh : core.TriMesh
        The object's triangles, in object space.
    N : int
    """

    def __init__(self, core, mesh, N, singularities=None):
        self.core, self.mesh = core, mesh
        self.bundle = core.FaceTangentBundle(mesh)
        self.session = core.FieldEditSession(self.bundle, N)
        self.singular = None if singularities is None else core.SingularityEditSession(self.bundle, N, *singularities)
        self._moved = False  # a singularity moved
        self._carried = None  # the singular vertex being dragged
        self.hard = True
        self.hover_face = -1
        self._drag = None  # (face, point on it where the drag started)
        self._last = None  # the face of the constraint edited last
        self._field = None  # the field for the constraints now, once asked for

    @property
    def edited(self):
        """Whether any constraint was set, or any singularity moved (the field is then
        the session's)."""
        return self._moved if self.singular is not None else bool(self.session.constraints[0].size)

    def hover(self, origin, direction):
        """The face under a ray (-1 for none), remembered for drawing."""
        self.hover_face, _ = self.core.ray_hit(self.mesh, origin, direction)
        return self.hover_face

    def press(self, origin, direction, shift=False, ctrl=False):
        """A click: start a drag at the face hit, or (Ctrl) remove the nearest constraint.
        Returns whether the click met the surface."""
        face, point = self.core.ray_hit(self.mesh, origin, direction)
        if face < 0:
            return False
        if self.singular is not None:
            vertices = self.singular.singularities[0]
            if vertices.size:
                distance = np.linalg.norm(self.mesh.V[vertices] - point, axis=1)
                reach = 3 * np.sqrt(self.mesh.face_areas.mean())
                self._carried = int(vertices[np.argmin(distance)]) if distance.min() <= reach else None
            return True
        spaces = self.session.constraints[0]
        if ctrl:
            if spaces.size:
                nearest = spaces[np.argmin(np.linalg.norm(self.mesh.barycenters[spaces] - point, axis=1))]
                self.session.remove(int(nearest))
                self._field = None
            return True
        if not shift:
            for space in spaces:
                if space != face:
                    self.session.remove(int(space))
            self._field = None
        self._drag = (face, point)
        return True

    def move(self, origin, direction):
        """The mouse moved: while dragging, the dragged face's direction (or the carried
        singularity) follows it."""
        if self._carried is not None:
            return self._carry(origin, direction)
        if self._drag is None:
            self.hover(origin, direction)
            return False
        face, start = self._drag
        normal = self.mesh.face_normals[face]
        along = float(np.dot(direction, normal))
        if abs(along) < 1e-12 * np.linalg.norm(direction):
            return False  # the ray runs along the face's plane
        point = np.asarray(origin) + np.dot(start - np.asarray(origin), normal) / along * np.asarray(direction)
        drag = point - start
        drag -= np.dot(drag, normal) * normal
        if np.linalg.norm(drag) <= 1e-9 * self.mesh.bounding_box_diagonal:
            return False
        self.session.set(face, drag, hard=self.hard)
        self._last, self._field = face, None
        return True

    def _carry(self, origin, direction):
        face, point = self.core.ray_hit(self.mesh, origin, direction)
        if face < 0:
            return False
        corners = self.mesh.F[face]
        to = int(corners[np.argmin(np.linalg.norm(self.mesh.V[corners] - point, axis=1))])
        taken = set(self.singular.singularities[0].tolist()) - {self._carried}
        if to == self._carried or to in taken or self.mesh.is_boundary_vertex[to]:
            return False
        self.singular.move(self._carried, to)
        self._carried, self._moved, self._field = to, True, None
        return True

    def release(self):
        """The drag ends."""
        self._drag = self._carried = None

    def toggle_hard(self):
        """Make new constraints, and the one edited last, soft (or hard again)."""
        self.hard = not self.hard
        spaces, targets, _ = self.session.constraints
        if self._last is not None and self._last in spaces:
            power = targets[np.flatnonzero(spaces == self._last)[0]]
            self.session.set(self._last, np.exp(1j * np.angle(power) / self.session.N), hard=self.hard)
            self._field = None

    def field_raw(self):
        """(nF, N) complex128 the field's unit vectors for the constraints now."""
        if self._field is None:
            raw = (self.singular.field().field if self.singular is not None else self.session.field()).raw
            self._field = raw / np.maximum(np.abs(raw), 1e-300)
        return self._field

    def extrinsic(self):
        """(nF, N, 3) float64 the field's vectors in object space, for storing on the mesh."""
        return self.bundle.to_extrinsic(np.arange(self.bundle.n_spaces), self.field_raw())
