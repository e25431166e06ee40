"""Directional Fields for Blender: the Blender layer over ``core``.

Only registers; the work is in ``operators`` (what runs), ``panels`` (the sidebar
tab), ``properties`` (scene settings), ``mesh_data`` (mesh and field arrays) and
``results`` (writers of Blender data).
"""

from . import operators, panels, properties

_modules = (properties, operators, panels)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
