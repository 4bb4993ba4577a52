"""Initial states (docs/model.md §5): random hard-sphere packings, or a frame of a GSD file.

Random states come from the event-driven Lubachevsky–Stillinger compression of spheropack
(Lubachevsky & Stillinger, J. Stat. Phys. 60, 1990; the paper cites the equivalent procedures of
Rintoul & Torquato 1996, Clarke & Wiley 1987, Jodrey & Tory 1985): N points with random
positions and velocities collide elastically while their diameters grow at the dimensionless
rate ``GROWTH_RATE`` until the packing fraction of spheres of diameter d_c (slightly more, see
``PACK_MARGIN``) is reached. The result is then checked by our own pair search: no pair may be
closer than d_c. A GSD frame must hold no overlapping spheres (R >= 2a); pairs closer than d_c
are pushed to contact by the excluded-volume step before the run starts.
"""

from __future__ import annotations

import importlib.metadata
import math

import numpy as np
import spheropack

from dipsim.cell_list import neighbor_pairs
from dipsim.errors import InputError
from dipsim.excluded_volume import resolve_overlaps
from dipsim.periodic_box import wrap
from dipsim.trajectory import read_frame

GROWTH_RATE = 0.02  # Gamma = (d<d>/dt) / v_th; spheropack's default, far from crystallising
PACK_MARGIN = 1e-9  # pack at d_c (1 + margin) so that round-off cannot put a pair below d_c
_L_MATCH = 1e-6  # relative: GSD stores the box in float32


def random_packing(
    n_particles: int,
    box_length: float,
    diameter: float,
    seed: int,
) -> tuple[np.ndarray, dict]:
    """N random non-overlapping spheres of diameter >= ``diameter`` in [0, L)^3.

    Returns positions (N, 3) float64 and a JSON-able record of how they were made.
    """
    L = float(box_length)
    d_pack = float(diameter) * (1.0 + PACK_MARGIN)
    density = n_particles * math.pi / 6.0 * d_pack**3 / L**3
    try:
        result = spheropack.pack(
            n_particles,
            radii=0.5 * d_pack,
            container=spheropack.PeriodicBox(L),
            density=density,
            growth_rate=GROWTH_RATE,
            seed=int(seed),
            strict=True,
        )
    except spheropack.PackingError as err:
        raise InputError(
            f"system.volume_fraction: the Lubachevsky-Stillinger compression stopped ({err})"
        ) from None
    x = wrap(result.positions, L)
    i, j, dx = neighbor_pairs(x, L, float(diameter))
    if len(i):
        r = float(np.sqrt(np.min(np.einsum("kd,kd->k", dx, dx))))
        raise RuntimeError(f"spheropack returned a pair at R = {r!r} < d_c = {diameter}")
    info = {
        "method": "Lubachevsky-Stillinger (spheropack)",
        "spheropack_version": importlib.metadata.version("spheropack"),
        "growth_rate": GROWTH_RATE,
        "collision_rule": result.collision_rule,
        "seed": int(seed),
        "pack_diameter": d_pack,
        "packed_density": float(result.density),
        "n_collisions": int(result.n_collisions),
        "reduced_pressure": float(result.reduced_pressure),
        "status": result.status,
    }
    return x, info


def frame_state(
    path: str,
    n_particles: int,
    box_length: float,
    contact_distance: float,
    ev_tolerance: float,
    ev_max_iterations: int,
) -> tuple[np.ndarray, dict]:
    """Positions of the last frame of a GSD file, checked against the configuration.

    N must equal n_particles and the box side agree with box_length to 1e-6 (float32 storage;
    the configuration's L is used). Overlapping spheres (R < 2a) are an error; pairs closer than
    d_c are pushed to contact by the excluded-volume step.
    """
    try:
        x, L_file = read_frame(path, -1)
    except (OSError, ValueError, RuntimeError) as err:
        raise InputError(f"system.initial: cannot read a frame of {path!r} ({err})") from None
    L = float(box_length)
    if len(x) != n_particles:
        raise InputError(f"system.initial: {path!r} holds {len(x)} particles, config {n_particles}")
    if not np.isfinite(x).all():
        bad = int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])
        raise InputError(f"system.initial: sphere {bad} of {path!r} has a non-finite position")
    if not abs(L_file - L) <= _L_MATCH * L:  # not <=: a NaN box side is a mismatch too
        raise InputError(f"system.initial: {path!r} has box side {L_file}, config {L}")
    x = wrap(x, L)
    i, j, dx = neighbor_pairs(x, L, 2.0)
    if len(i):
        r = np.sqrt(np.einsum("kd,kd->k", dx, dx))
        k = int(np.argmin(r))
        raise InputError(
            f"system.initial: spheres {i[k]} and {j[k]} of {path!r} overlap (R = {r[k]:.6g} < 2)"
        )
    ev = resolve_overlaps(x, L, contact_distance, ev_tolerance, ev_max_iterations, step=0)
    if not ev.converged:
        raise InputError(
            f"system.initial: excluded volume did not converge in {ev_max_iterations} iterations"
        )
    info = {
        "method": "GSD frame",
        "path": str(path),
        "frame": -1,
        "contacts_resolved": len(ev.contacts),
        "ev_iterations": ev.iterations,
    }
    return ev.positions, info
