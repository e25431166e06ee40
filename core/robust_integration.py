"""Seamless integration that falls back rather than fails: the one policy the quad
remesher and the Parameterize operator share.

Rounding is discrete, and an integration can miss what it was asked for: singularities
off the grid, boundary vertices off their isolines, folds left. Rounded again one value at
a time (greedy, slower), the integers often succeed where the batch's did not (another
order of choices); the factorization is reused for that (:class:`SeamlessIntegrator`).
Where rounding the singular values fails outright, the integration keeps the integer
jumps only, and where the boundary cannot be put on isolines, it lets the boundary go.

Example: the torus' smoothest cross field, integrated with its cones on the grid and
without folds

>>> import numpy as np
>>> from core import FaceTangentBundle, TriMesh, power_field, principal_matching, read_mesh, split_cones
>>> from core.robust_integration import robust_seamless_integration
>>> torus = read_mesh("../shared/data/torus.obj")
>>> mesh = TriMesh(torus.V, torus.F)
>>> field = split_cones(principal_matching(power_field(FaceTangentBundle(mesh), 4).to_raw()))
>>> spacing = 4 * np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1).mean()
>>> found = robust_seamless_integration(field, 1 / spacing, round_singularities=True, injective=True)
>>> found.round_singularities, found.integration.unrounded_singularities, found.integration.flipped
(True, 0, 0)
"""

from dataclasses import dataclass

import numpy as np

from .errors import DirectionalError
from .seamless import SeamlessIntegrator


@dataclass(frozen=True, eq=False)
class RobustIntegration:
    """What :func:`robust_seamless_integration` found.

    Attributes
    ----------
    integration : SeamlessIntegration
    round_singularities : bool
        Whether the singular values were rounded (as asked, or not after a failure).
    boundary_isolines : bool
        Whether the boundary was put on isolines (as asked, or not after a failure).
    rounding : str
        The rounding of the result kept: "batch" or "greedy".
    off_grid : int
        Singular vertices whose values are not all integers, where their rounding was
        asked (whether or not it was kept); 0 otherwise.
    """

    integration: object
    round_singularities: bool
    boundary_isolines: bool
    rounding: str
    off_grid: int = 0


def _off_grid(integration, cones):
    """Vertices among ``cones`` ((s,) int64) whose function values are not all integers."""
    cut = integration.cut
    singular = np.isin(cut.to_original, cones)
    values = integration.functions[singular]
    off = np.abs(values - np.rint(values)).max(axis=1, initial=0) > 1e-6
    return len(np.unique(cut.to_original[singular][off]))


def _faults(integration, injective):
    """(values off the grid or their isoline, folds if fold-overs were to be removed)."""
    return (integration.unrounded_singularities + integration.unrounded_boundary,
            integration.flipped if injective else 0)


def robust_seamless_integration(field, scale=1.0, round_singularities=False, boundary_isolines=False,
                                injective=False, progress=None, **options):
    """A seamless integration of the field, with the fallbacks that rounding needs.

    Settings are tried in turn: as asked; then without rounding the singular values;
    then without the boundary on isolines, each only where it was asked. Under each, the
    batch rounding comes first; where it fails or misses what was asked (singularities
    off the grid, boundary vertices off their isolines, folds with ``injective``), the
    values are rounded again one at a time with the same factorization, and the result
    with fewer faults (first those off the grid, then folds; batch where they tie) is
    kept.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
    scale : float
    round_singularities, boundary_isolines, injective : bool
        As in :class:`SeamlessIntegrator`.
    progress : callable(fraction, text), optional
        Called while setting up, rounding and untangling (see :class:`SeamlessIntegrator`).
    **options
        The other settings of :class:`SeamlessIntegrator` (``integral``, ``reduction``,
        ``groups``, ``lengths``, ``density``) and ``reround`` of its ``integrate``.

    Returns
    -------
    RobustIntegration

    Raises
    ------
    DirectionalError
        The last setting's error, where every setting fails.
    """
    reround = options.pop("reround", True)
    settings = [(round_singularities, boundary_isolines)]
    if round_singularities:
        settings.append((False, boundary_isolines))
    if boundary_isolines:
        settings.append((False, False))
    error = None
    for singular, on_isolines in settings:
        try:
            integrator = SeamlessIntegrator(field, scale, round_singularities=singular, injective=injective,
                                            boundary_isolines=on_isolines, progress=progress, **options)
        except DirectionalError as failure:
            error = failure
            continue
        found = {}
        for rounding in ("batch", "greedy"):
            if found and (not integrator.integral or _faults(found["batch"], injective) == (0, 0)):
                break
            try:
                found[rounding] = integrator.integrate(rounding, reround, progress)
            except DirectionalError as failure:
                error = failure
        if found:
            rounding = min(found, key=lambda r: _faults(found[r], injective))  # batch where they tie
            result = found[rounding]
            off_grid = 0
            if round_singularities:
                off_grid = (result.unrounded_singularities if singular
                            else _off_grid(result, integrator.matched.sing_local_cycles))
            return RobustIntegration(result, singular, on_isolines, rounding, off_grid)
    raise error
