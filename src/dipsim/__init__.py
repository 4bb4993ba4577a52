"""dipsim: dipolophoresis (DEP + ICEP) of ideally polarizable spheres.

Units throughout: length a (sphere radius), velocity U0 = eps a E0^2 / eta, time a / U0.
The field is along z.

``dipsim.velocities`` is the function (docs/model.md §8); it hides the module of that name as an
attribute, so the model class is exported here too (``from dipsim.velocities import
VelocityModel`` reads the module and works as well).
"""

from dipsim._version import __version__
from dipsim.api import analyze, run
from dipsim.far_field.plan import far_field_velocities
from dipsim.pair.table import pair_functions, radial_velocity
from dipsim.velocities import VelocityModel, velocities

__all__ = [
    "VelocityModel",
    "__version__",
    "analyze",
    "far_field_velocities",
    "pair_functions",
    "radial_velocity",
    "run",
    "velocities",
]
