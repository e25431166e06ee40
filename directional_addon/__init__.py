"""Directional Fields for Blender: the Blender layer over ``core``.

Only registers; the work is in ``operators`` (what runs), ``panels`` (the sidebar
tab), ``properties`` (scene settings), ``presets`` (Quad Remesh presets), ``mesh_data``
(mesh and field arrays) and ``results`` (writers of Blender data).
"""

import os
import re
import sys

from . import operators, panels, presets, properties

_modules = (properties, presets, operators, panels)
_WHEELS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "wheels")


def wheel_mismatch(wheels=_WHEELS, running=sys.version_info[:2]):
    """A message where the package's bundled wheels (in the folder ``wheels``) are for
    another Python than the ``running`` one ((major, minor)), else None."""
    names = os.listdir(wheels) if os.path.isdir(wheels) else []  # none: run from the sources
    bundled = sorted({m.group(1) for m in map(re.compile(r"-cp3(\d+)-").search, names) if m})
    if not bundled or str(running[1]) in bundled:
        return None
    made_for = ", ".join(f"3.{minor}" for minor in bundled)
    return (f"Directional Fields: this package bundles scipy for Python {made_for}, but this Blender runs "
            f"Python {running[0]}.{running[1]}. Install the package made for your Blender version "
            f"(-py{running[0]}{running[1]}- in its name).")


def register():
    message = wheel_mismatch()
    if message:
        raise RuntimeError(message)
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
