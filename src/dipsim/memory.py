"""Memory a run and its analysis need, estimated before anything starts (docs/model.md §8).

A run that cannot fit is refused with one line instead of being killed by the kernel hours in.
The estimate adds up the arrays the run allocates (the far-field mesh of
`far_field.parameters`, per-particle arrays, the Verlet lists' pairs, the initial packing) and
those its analysis holds (`analysis_bytes`); `check_memory` alone decides. The constants are
measured peak resident sizes (tests/test_memory.py holds the estimate of a real run to them).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from dipsim.config import RunConfig
from dipsim.errors import InputError
from dipsim.far_field.mesh import SPREAD_CHUNKS
from dipsim.far_field.moment_sums import moment_sum_parameters
from dipsim.far_field.parameters import far_field_parameters
from dipsim.velocities import NEAR_FIELD_SKIN

# Interpreter, numpy, numba and the compiled kernels: peak RSS of a 100-sphere run, 0.31 GB.
PROCESS_BYTES = 320e6
# Per sphere: state, velocities, checkpoint copies, the real-space sum's 16 block rows (3 x 8 B
# each) and the mesh's window weights (~2 kB).
PARTICLE_BYTES = 2000
# Per Verlet-list pair (near field, r_nf + NEAR_FIELD_SKIN): the search buffers, the sorted
# list, the pairs closer than r_nf with their separations and pair functions.
PAIR_BYTES = 250
# Per pair of the particle stress's list at its r_cut (`particle_stress`, at the frames it is
# evaluated): the search buffers (i, j, dx, r: 48 B, 1.2x the mean count) and the real-space
# sum's contiguous copies.
STRESS_PAIR_BYTES = 100
# spheropack's Lubachevsky-Stillinger packing: ~210 B per a^3 of box (measured: 0.18 GB for
# 20000 spheres at phi = 0.1, 0.057 GB at phi = 0.3, the same per box volume).
PACKING_BYTES_PER_VOLUME = 210
# Analysis (`dipsim analyze`): never every frame (analysis.registry). Its peak is the largest of
# its phases: the stream (a chunk of positions and velocities, frames.BYTES_PER_SPHERE_FRAME,
# the contacts of its steps, and the approach angles' look-back of positions, twice while a
# chunk joins it), the subsampled frames with the shell pairs kept beside them, the MSD's FFT
# batch (frames.CHUNK_BYTES); the per-step contact counts are kept as blocking levels
# (analysis.blocking.BlockMoments: O(log steps), nothing per step).
POSITION_BYTES = 24  # a sphere's position in one frame, float64
# The contacts of a chunk, per contact and step: a schema-2 file's angle class (1 B; schema 3
# holds at most 100 classes per step, so this bounds it) and the onsets' share (~1 % of them,
# ~150 B each with their approach and sign), and the working arrays (16 B per record, at most
# contacts.CHUNK_RECORDS at a time: the sign of shell pairs, the histogram of a schema-2 file's
# classes); contacts per sphere and step 3 (phi / 0.59)^2.5, above those measured (0.0008, 0.3,
# 1.95, 2.6 at phi = 0.1, 0.3, 0.5, 0.59)
CONTACT_RECORD_BYTES = 2.5
# a shell pair's frame, Theta and R (24 B), twice while the frames' pairs are joined; pairs per
# sphere and frame as in an ideal gas, phi R_shell^3 / 2 (2.3 measured at phi = 0.5, 2.2 so)
SHELL_PAIR_BYTES = 48


def mesh_bytes(grid: int, window_width: int) -> int:
    """The far-field mesh (`far_field.mesh.FourierMesh`): spreading grids and padded fields
    (axis 2 padded by w + 2 (w // 2 + 1)), the folded grid, three multipliers of the r2c
    half-spectrum, its product buffer, the full complex spectrum of the field pair, and one
    evaluation's spectrum, complex field pair and third real field."""
    p, w = grid, window_width
    padded = p + 2 * (w // 2 + 1) + w
    half = p * p * (p // 2 + 1)
    steady = 8 * p * p * padded * (SPREAD_CHUNKS + 3) + 8 * p**3 + 4 * 16 * half + 16 * p**3
    return steady + 16 * half + 16 * p**3 + 8 * p**3


def run_bytes(config: RunConfig) -> int:
    """Arrays of a run (beyond `PROCESS_BYTES`)."""
    s, p = config.system, config.physics
    far = far_field_parameters(s.n_particles, s.box_length, p.mechanism, p.tolerance)
    reach = p.near_field_cutoff + NEAR_FIELD_SKIN if p.near_field_cutoff else 0.0
    pairs_per_sphere = 0.5 * s.volume_fraction * reach**3  # (4/3 pi r^3) n / 2, n = phi / (4/3 pi)
    packing = PACKING_BYTES_PER_VOLUME * s.box_length**3 if s.initial == "random" else 0
    particles = s.n_particles * (PARTICLE_BYTES + PAIR_BYTES * pairs_per_sphere)
    stress = 0.0
    if config.output.stress_every:
        r_cut = moment_sum_parameters(
            s.n_particles, s.box_length, p.tolerance, p.near_field_cutoff
        ).r_cut
        stress = STRESS_PAIR_BYTES * s.n_particles * 0.5 * s.volume_fraction * r_cut**3
    return int(mesh_bytes(far.grid, far.window_width) + particles + packing + stress)


def analysis_bytes(config: RunConfig) -> int:
    """Arrays of the run's analysis (`dipsim analyze` with its default parameters): bounded in
    the number of frames (see the constants)."""
    # here, not above: dipsim.analysis imports rundir, which imports this module
    from dipsim.analysis.contacts import CHUNK_RECORDS
    from dipsim.analysis.frames import BYTES_PER_SPHERE_FRAME, CHUNK_BYTES, chunk_frames
    from dipsim.analysis.summary import AnalysisParameters

    p, N = AnalysisParameters(), config.system.n_particles
    frames = config.run.n_steps // config.output.every + 1
    chunk = min(chunk_frames(N), frames)
    dt_frame = config.output.every * config.run.dt
    look_back = min(math.ceil(p.contact_approach_max_time / dt_frame), frames)
    joined = chunk if frames > chunk else 0  # a chunk joins the look-back's frames
    stream = N * (BYTES_PER_SPHERE_FRAME * chunk + POSITION_BYTES * (2 * look_back + joined))
    records = 3.0 * (config.system.volume_fraction / 0.59) ** 2.5 * N * chunk * config.output.every
    stream += CONTACT_RECORD_BYTES * records + 16 * min(records, CHUNK_RECORDS)
    sampled = min(frames, max(p.min_separation_max_frames, p.contact_shell_max_frames))
    shell = min(frames, p.contact_shell_max_frames)
    r_shell = config.physics.contact_distance + p.contact_shell_delta
    pairs = 0.5 * config.system.volume_fraction * r_shell**3 * N * shell
    structure = POSITION_BYTES * N * sampled + SHELL_PAIR_BYTES * pairs
    return int(max(stream, structure, CHUNK_BYTES))


def available_bytes() -> int:
    """Memory the machine can give now: MemAvailable of /proc/meminfo, else free pages."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _refuse(config: RunConfig, need: int, parts: str) -> None:
    """InputError (one line) when `need` bytes exceed the available memory."""
    available = available_bytes()
    if need > available:
        raise InputError(
            f"system.n_particles = {config.system.n_particles}: needs about {need / 1e9:.3g} GB "
            f"({parts}) but {available / 1e9:.3g} GB are available; use fewer particles or fewer "
            "frames (a larger output.every or a shorter run.t_total)"
        )


def _frames(config: RunConfig) -> int:
    return config.run.n_steps // config.output.every + 1


def check_memory(config: RunConfig) -> None:
    """InputError (one line) when the run or its analysis cannot fit in the available memory."""
    run, analysis = run_bytes(config), analysis_bytes(config)
    parts = f"run {run / 1e9:.3g} GB, analysis of {_frames(config)} frames {analysis / 1e9:.3g} GB"
    _refuse(config, PROCESS_BYTES + max(run, analysis), parts)


def check_analysis_memory(config: RunConfig) -> None:
    """InputError (one line) when the analysis of a run of `config` cannot fit (`dipsim analyze`
    on another machine than the run's, or after memory got scarce)."""
    analysis = analysis_bytes(config)
    _refuse(config, PROCESS_BYTES + analysis, f"analysis of {_frames(config)} frames")
