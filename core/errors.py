"""Exception types raised by the numerical core.

Every error the core raises on bad input derives from :class:`DirectionalError`,
so that callers (the Blender operators, scripts) can catch one type and show the
message to a person. Messages say what is wrong and, where possible, where.

Example: bad input raises an error of the core's own, naming the elements

>>> import numpy as np
>>> import core
>>> try:
...     core.TriMesh(np.zeros((3, 3)), [[0, 1, 2]])
... except core.DirectionalError as error:
...     print(type(error).__name__)
DegenerateFaceError
"""


class DirectionalError(Exception):
    """Base class of every error raised by the core on bad input."""


class MeshError(DirectionalError):
    """The mesh cannot be used (empty, out-of-range indices, NaN coordinates...).

    Parameters
    ----------
    message : str
        With ``{faces}`` where the faces at fault are named, when ``faces`` is given.
    faces : (k,) int, optional
        The faces at fault: :meth:`with_faces` names others in their place (a caller's
        own numbering, e.g. Blender's polygons for the triangles of the mesh).
    """

    def __init__(self, message, faces=None):
        self.template, self.faces = message, None if faces is None else [int(f) for f in faces]
        super().__init__(message if faces is None else message.format(faces=_examples(self.faces)))

    def with_faces(self, faces):
        """The same error naming ``faces`` instead."""
        return type(self)(self.template, faces)


def _examples(ids, limit=5):
    shown = ", ".join(str(i) for i in ids[:limit])
    return shown + (f" and {len(ids) - limit} more" if len(ids) > limit else "")


class NonManifoldError(MeshError):
    """An edge has more than two faces, or the faces around a vertex form several fans."""


class OrientationError(MeshError):
    """Neighbouring faces disagree on their orientation, though the surface is orientable."""


class NonOrientableError(MeshError):
    """The surface cannot be oriented consistently (a Moebius strip, a Klein bottle...)."""


class DegenerateFaceError(MeshError):
    """A face repeats a vertex or has (numerically) zero area."""


class FileFormatError(DirectionalError):
    """A file could not be parsed; the message names the file and the line."""


class FieldError(DirectionalError):
    """A field does not fit the tangent bundle or the operation asked for."""


class UnsupportedError(DirectionalError):
    """The operation is not defined for this tangent bundle or field type."""


class SettingsError(DirectionalError):
    """Settings that do not go together or that the method does not take (an unknown
    method, symmetry with curvature alignment, a frame field with N other than 4...)."""


class SingularSystemError(FieldError):
    """A linear system of the computation is singular: the mesh (or one of its parts) is
    too small or too thin for it (a few triangles, needle triangles), or the constraints
    leave nothing to solve for."""
