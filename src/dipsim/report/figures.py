"""The paper's figures, each declared once as a `Figure`: what it draws and what its table and
notes say (docs/model.md §7). `dipsim.report.build_report` turns them into PNGs and report.md.

fig1 snapshots at the phi closest to 0.10, 0.25, 0.59 (last frame, coloured by height);
fig2a D_xx (x, y averaged) and D_zz vs phi, inset MSD at the phi closest to 0.5; fig2b velocity
standard deviations vs phi; fig5 p(r, z) at up to six phi (closest to 0.1 ... 0.59); fig6a P(N)
for <N> = 15 at up to six phi with Poisson; fig6b sigma_N / max over phi for <N> = 5, 10, 20;
fig9a contacts per particle (total, attractive, repulsive) vs phi, present (per_step, shell)
and events (onset, approach); fig9b repulsive fraction f under every definition, by Theta_c and
by the pair's sign; fig9c P(Theta) of contacts (time-weighted, at onset, by approach), f per step
at other Theta_c;
fig10a U_r(Theta) for R/a in {2.01, 2.05, 2.1, 2.2, 2.5, 3}, inset U_r(pi/2) / |U_r(0)| vs R
(from the exact pair functions); fig10b the time-averaged minimum separation vs phi with the
changeover distance (ratio = 1) dashed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np

from dipsim.analysis.contacts import DEFINITIONS, SIGN_DEFINITIONS, THETA_C
from dipsim.contact_log import ANGLE_EDGES
from dipsim.pair.table import (
    changeover_distance,
    equator_pole_ratio,
    radial_velocity,
    radial_velocity_curves,
)
from dipsim.plotting import (
    plot_contact_angles,
    plot_msd,
    plot_occupancy_curves,
    plot_pair_distribution,
    plot_pair_radial_velocity,
    plot_versus_phi,
)
from dipsim.render import Snapshot, draw_snapshot, load_snapshot
from dipsim.report.groups import Group, PointResult, closest, spread

SNAPSHOT_PHI = (0.10, 0.25, 0.59)
MSD_PHI = 0.5
PAIR_PHI = (0.1, 0.2, 0.3, 0.4, 0.5, 0.59)
OCCUPANCY_MEAN_COUNT = 15
SIGMA_MEAN_COUNTS = (5, 10, 20)
CONTACT_SHELL = (2.0, 2.5)  # a: the shell of p(r, z) summarized at the pole and the equator
THETA_C_FRACTIONS = ("0.05", "0.08", "0.11", "0.14", "0.2")
_DIFFUSIVITY = "a U0"


@dataclass(frozen=True)
class Data:
    """What a figure reads: the main series (drawn), every group (tabled), the mechanism and
    the radial velocity u(r, theta, mechanism) of fig. 10 (the exact pair functions)."""

    main: list[Group]
    all_groups: list[Group]
    mechanism: str = "dip"
    radial_velocity: Callable = radial_velocity


Table = tuple[list[str], list[list[str]]]


@dataclass(frozen=True)
class Figure:
    """One report figure: its title, PNG name, the plot (a matplotlib figure, or None to skip
    it), its table (header, rows) and its notes, each a function of the `Data`."""

    title: str
    image: str
    draw: Callable[[Data], object]
    table: Callable[[Data], Table]
    notes: Callable[[Data], list[str]] = field(default=lambda d: [])


def pm(value, error=None, digits: int = 4) -> str:
    """'value ± error' for tables ('n/a' for a missing value)."""
    if value is None or not np.isfinite(value):
        return "n/a"
    if error is None or not np.isfinite(error):
        return f"{value:.{digits}g}"
    return f"{value:.{digits}g} ± {error:.2g}"


def _rows(d: Data, cells: Callable[[Group], list[str]]) -> list[list[str]]:
    """One table row per group: series, phi, then ``cells(group)``."""
    return [[g.series, f"{g.phi:.4g}", *cells(g)] for g in d.all_groups]


def _scalar(g: Group, key) -> tuple[float, float]:
    """A summary scalar by its key, or by its path (key, name, ...) in nested entries."""
    return g.scalar(key) if isinstance(key, str) else g.scalar(*key)


def versus_phi(
    title, image, quantities, ylabel, units, notes=lambda d: [], table=None, extra=None
) -> Figure:
    """A figure of summary scalars (a key, or a path into nested entries) against phi (main
    series; a value flagged ``diffusive_window: false`` is drawn hollow) with, unless ``table``
    is given, the table of those scalars for every group. ``extra(ax, data)`` adds to the plot."""

    def draw(d: Data):
        fig, ax = plt.subplots(figsize=(6, 4.5))
        phi = [g.phi for g in d.main]
        for key, label in quantities:
            values = np.array([_scalar(g, key) for g in d.main])
            hollow = [isinstance(key, str) and not g.flag(key, "diffusive_window") for g in d.main]
            plot_versus_phi(
                ax, phi, values[:, 0], values[:, 1], label=label, ylabel=ylabel, hollow=hollow
            )
        if len(quantities) > 1:
            ax.legend(fontsize="small", loc="upper left")
        if extra is not None:
            extra(ax, d)
        return fig

    def scalars(d: Data) -> Table:
        header = ["series", "phi", *(f"{label} ({units})" for _, label in quantities)]
        return header, _rows(d, lambda g: [pm(*_scalar(g, k)) for k, _ in quantities])

    return Figure(title, image, draw, table or scalars, notes)


# --- fig. 1 -------------------------------------------------------------------------------


def _snapshot(r: PointResult) -> Snapshot:
    """The point's last frame: from its curves.npz, else from its trajectory."""
    c = r.curves
    if "snapshot_positions" not in c:
        return load_snapshot(r.run_dir, -1)
    return Snapshot(
        c["snapshot_positions"].astype(np.float64),
        c["snapshot_speed"].astype(np.float64),
        float(c["snapshot_box_length"]),
        float(c["snapshot_time"]),
        int(c["snapshot_frame"]),
    )


def _draw_snapshots(d: Data):
    chosen = closest(d.main, SNAPSHOT_PHI)
    fig = plt.figure(figsize=(5.5 * len(chosen), 5))
    for k, g in enumerate(chosen):
        snap = _snapshot(g.results[0])
        ax = fig.add_subplot(1, len(chosen), k + 1, projection="3d")
        draw_snapshot(ax, snap, "height")
        ax.set_title(rf"$\phi = {g.phi:.3g}$, $t = {snap.time:g}$ $a/U_0$", fontsize="medium")
    return fig


def _snapshot_table(d: Data) -> Table:
    rows = []
    for g in closest(d.main, SNAPSHOT_PHI):
        r = g.results[0]
        snap, s = _snapshot(r), r.point.config.system
        rows.append(
            [r.point.name, f"{g.phi:.4g}", str(s.n_particles), f"{s.box_length:.4g}"]
            + [str(snap.frame), f"{snap.time:g}"]
        )
    return ["run", "phi", "N", "L (a)", "frame", "t (a/U0)"], rows


FIG1 = Figure(
    "Fig. 1: snapshots",
    "fig1_snapshots.png",
    _draw_snapshots,
    _snapshot_table,
    lambda d: [
        f"Snapshots at the phi closest to {', '.join(map(str, SNAPSHOT_PHI))} (paper: box 20^3); "
        "colour = height z. Movies: `dipsim render RUN_DIR --movie`."
    ],
)


# --- fig. 2 -------------------------------------------------------------------------------


def _msd_inset(ax, d: Data):
    g = closest(d.main, [MSD_PHI])[0]
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, lo + (hi - lo) / 0.55)  # the data in the lower 55 %, the inset above it
    ins = ax.inset_axes([0.56, 0.56, 0.42, 0.42])
    curves = g.results[0].curves
    found = bool(curves.get("msd_window_found", True))
    window = tuple(curves["msd_window"]) if found else None
    plot_msd(ins, g.curve("msd_lag_time"), g.curve("msd"), window)
    ins.get_legend().remove()
    ins.set_title(rf"MSD, $\phi = {g.phi:.3g}$", fontsize="x-small")
    ins.tick_params(labelsize="xx-small")
    ins.xaxis.label.set_fontsize("x-small")
    ins.yaxis.label.set_fontsize("x-small")


def _diffusivity_table(d: Data) -> Table:
    def cells(g: Group):
        w = [r.summary.get("diffusive_window", {}) for r in g.results]
        window = "; ".join(f"[{x.get('start', 0):.3g}, {x.get('end', 0):.3g}]" for x in w)
        found = "yes" if all(x.get("found") for x in w) else "NO"
        keys = ("D_xx", "D_yy", "D_transverse", "D_zz")
        return [pm(*g.scalar(k)) for k in keys] + [window, found]

    header = ["series", "phi", "D_xx", "D_yy", "D_xx,yy mean", "D_zz", "window (a/U0)", "found"]
    return header, _rows(d, cells)


def _diffusivity_notes(d: Data) -> list[str]:
    g = closest(d.main, [MSD_PHI])[0]
    return [
        f"Units {_DIFFUSIVITY} (a^2 per a/U0). D = slope/2 of the MSD over the diffusive window, "
        "errors by blocking (Flyvbjerg & Petersen 1989). found = NO: no diffusive window, the "
        "value is not a diffusivity (run longer).",
        f"Inset: MSD per axis at phi = {g.phi:.4g} ({g.names}), window shaded.",
    ]


FIG2A = versus_phi(
    "Fig. 2a: hydrodynamic diffusivities",
    "fig2a_diffusivity.png",
    [("D_transverse", r"$D_{xx}$ ($x$, $y$ averaged)"), ("D_zz", r"$D_{zz}$")],
    r"$D$ $(a U_0)$",
    _DIFFUSIVITY,
    _diffusivity_notes,
    _diffusivity_table,
    _msd_inset,
)

FIG2B = versus_phi(
    "Fig. 2b: velocity fluctuations",
    "fig2b_velocity_std.png",
    [("velocity_std_x", r"$\sigma_{u_x}$"), ("velocity_std_z", r"$\sigma_{u_z}$")],
    r"velocity std $(U_0)$",
    "U0",
    lambda d: ["The mean velocity is zero in every frame (max frame mean: round-off)."],
    lambda d: (
        ["series", "phi", "std u_x (U0)", "std u_y (U0)", "std u_z (U0)", "max frame mean"],
        _rows(
            d,
            lambda g: (
                [pm(*g.scalar(f"velocity_std_{a}")) for a in "xyz"]
                + [pm(g.scalar("velocity_max_frame_mean")[0])]
            ),
        ),
    ),
)


# --- fig. 5 -------------------------------------------------------------------------------


def shell_means(g: Group):
    """p(r, z) at the peak and averaged over the contact shell at the pole and the equator."""
    p, e = g.curve("pair_p"), g.curve_error("pair_p")
    re, ze = g.results[0].curves["pair_r_edges"], g.results[0].curves["pair_z_edges"]
    r = 0.5 * (re[1:] + re[:-1])[:, None]
    z = 0.5 * (ze[1:] + ze[:-1])[None, :]
    R = np.hypot(r, z)
    polar = np.arctan2(r, np.abs(z))  # angle from the field axis
    shell = (R >= CONTACT_SHELL[0]) & (R < CONTACT_SHELL[1])
    out = []
    for mask in (shell & (polar < np.pi / 6), shell & (polar > np.pi / 3)):
        n = mask.sum()
        out.append((p[mask].mean(), np.sqrt((e[mask] ** 2).sum()) / n) if n else (np.nan,) * 2)
    k = np.unravel_index(np.argmax(p), p.shape)
    peak = (p[k], e[k], float(r[k[0], 0]), float(z[0, k[1]]))
    return peak, out[0], out[1]


def _draw_pair_distribution(d: Data):
    chosen = closest(d.main, PAIR_PHI)
    cols = min(3, len(chosen))
    rows_n = math.ceil(len(chosen) / cols)
    fig, axes = plt.subplots(
        rows_n, cols, figsize=(4.8 * cols, 4.2 * rows_n), squeeze=False, layout="constrained"
    )
    # one colour scale; the top 0.5 % of bins (the contact shell) saturate so the rest shows
    vmax = max(float(np.percentile(g.curve("pair_p"), 99.5)) for g in chosen)
    for ax, g in zip(axes.flat, chosen, strict=False):
        c = g.results[0].curves
        plot_pair_distribution(ax, c["pair_r_edges"], c["pair_z_edges"], g.curve("pair_p"), vmax)
        ax.set_title(rf"$\phi = {g.phi:.3g}$", fontsize="medium")
    for ax in axes.flat[len(chosen) :]:
        ax.set_visible(False)
    return fig


def _pair_table(d: Data) -> Table:
    def cells(g: Group):
        (pk, pe, pr, pz), pole, eq = shell_means(g)
        return [pm(pk, pe), f"({pr:.3g}, {pz:.3g})", pm(*pole), pm(*eq)]

    return ["series", "phi", "max p", "at (r, z) (a)", "pole p", "equator p"], _rows(d, cells)


FIG5 = Figure(
    "Fig. 5: pair distribution p(r, z)",
    "fig5_pair_distribution.png",
    _draw_pair_distribution,
    _pair_table,
    lambda d: [
        "p(r, z) about a probe particle (ideal gas = 1); errors from frame groups. pole / "
        f"equator: mean over the bins with {CONTACT_SHELL[0]:g} <= R < {CONTACT_SHELL[1]:g} a "
        "within 30 degrees of the field axis / of the equatorial plane.",
        f"Panels: phi closest to {', '.join(map(str, PAIR_PHI))}.",
    ],
)


# --- fig. 6 -------------------------------------------------------------------------------


def _mean_count_index(g: Group, m: float) -> int | None:
    counts = g.results[0].curves["occupancy_mean_counts"]
    k = int(np.argmin(np.abs(counts - m)))
    return k if np.isclose(counts[k], m) else None


def _occupancy_curves(d: Data, m: int):
    curves = []
    for g in spread(d.main, 6):
        k = _mean_count_index(g, m)
        if k is not None:
            p = g.curve("occupancy_distributions")[k]
            curves.append((rf"$\phi = {g.phi:.3g}$", np.arange(p.size), p))
    return curves


def _draw_occupancy(d: Data):
    curves = _occupancy_curves(d, OCCUPANCY_MEAN_COUNT)
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(5, 4))
    plot_occupancy_curves(ax, curves, OCCUPANCY_MEAN_COUNT)
    return fig


def _occupancy_table(d: Data) -> Table:
    m = OCCUPANCY_MEAN_COUNT

    def cells(g: Group):
        k = _mean_count_index(g, m)
        p = g.curve("occupancy_distributions")[k] if k is not None else np.zeros(0)
        return [pm(*g.scalar(f"sigma_N_{m}")), f"{math.sqrt(m):.4g}"] + [
            pm(p[m] if p.size > m else math.nan)
        ]

    header = ["series", "phi", f"sigma_N (<N> = {m})", "Poisson sqrt(<N>)", f"P(N = {m})"]
    return header, _rows(d, cells)


def _occupancy_notes(d: Data) -> list[str]:
    m = OCCUPANCY_MEAN_COUNT
    notes = (
        []
        if _occupancy_curves(d, m)
        else [f"No run has <N> = {m} cells (needs N >= {8 * m}); figure skipped."]
    )
    return notes + [f"Cubic cells of volume <N> V_p / phi placed at random, <N> = {m}."]


FIG6A = Figure(
    "Fig. 6a: occupancy distribution",
    "fig6a_occupancy.png",
    _draw_occupancy,
    _occupancy_table,
    _occupancy_notes,
)


def _sigma_tops(groups: list[Group]) -> dict[int, float]:
    """The largest sigma_N over phi of each <N>, for the normalization."""
    tops = {}
    for m in SIGMA_MEAN_COUNTS:
        values = [g.scalar(f"sigma_N_{m}")[0] for g in groups]
        tops[m] = np.nanmax(values) if np.isfinite(values).any() else math.nan
    return tops


def _draw_sigma(d: Data):
    fig, ax = plt.subplots(figsize=(5, 4))
    phi, tops = [g.phi for g in d.main], _sigma_tops(d.main)
    for m in SIGMA_MEAN_COUNTS:
        v = np.array([g.scalar(f"sigma_N_{m}") for g in d.main]) / tops[m]
        plot_versus_phi(ax, phi, v[:, 0], v[:, 1], label=rf"$\langle N\rangle = {m}$")
    ax.set_ylabel(r"$\sigma_N / \max_\phi \sigma_N$")
    ax.legend(fontsize="small")
    return fig


def _sigma_table(d: Data) -> Table:
    tops = {
        s: _sigma_tops([g for g in d.all_groups if g.series == s])
        for s in dict.fromkeys(g.series for g in d.all_groups)
    }

    def cells(g: Group):
        out = []
        for m in SIGMA_MEAN_COUNTS:
            v, e = g.scalar(f"sigma_N_{m}")
            top = tops[g.series][m]
            out += [pm(v, e), pm(v / top, e / top, 3)]
        return out + [pm(*g.scalar("occupancy_exponent"))]

    header = ["series", "phi"]
    for m in SIGMA_MEAN_COUNTS:
        header += [f"sigma_N({m})", f"normalized ({m})"]
    return header + ["exponent of sigma_N ~ <N>^b"], _rows(d, cells)


FIG6B = Figure(
    "Fig. 6b: number-density fluctuations",
    "fig6b_sigma_N.png",
    _draw_sigma,
    _sigma_table,
    lambda d: ["Normalized by the largest sigma_N over phi within the series (its error ignored)."],
)


# --- fig. 9 -------------------------------------------------------------------------------

_KINDS = ("total", "attractive", "repulsive")
_PER_PARTICLE = (
    "contacts_per_particle",
    "attractive_contacts_per_particle",
    "repulsive_contacts_per_particle",
)
_BY_DEFINITION = "contacts_by_definition"
# fig. 9a's panels: contacts present at an instant (per step, per frame) and contact events
_INSTANT, _EVENTS = ("per_step", "shell"), ("onset", "approach")
_SIGN = "repulsive_fraction_by_sign"


def _by_definition(g: Group, definition: str, *path: str) -> tuple[float, float]:
    return g.scalar(_BY_DEFINITION, definition, *path)


def _missing_sign(d: Data) -> list[Group]:
    """Groups analysed before the sign classification (their summaries lack its keys)."""
    return [
        g
        for g in d.all_groups
        if any(_SIGN not in r.summary.get(_BY_DEFINITION, {}).get("onset", {}) for r in g.results)
    ]


def _draw_contacts(d: Data):
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    phi = [g.phi for g in d.main]
    for key, kind in zip(_PER_PARTICLE, _KINDS, strict=True):
        v = np.array([g.scalar(key) for g in d.main])
        plot_versus_phi(left, phi, v[:, 0], v[:, 1], label=f"{kind} (per_step)")
    for definition, ax in [*((k, left) for k in _INSTANT[1:]), *((k, right) for k in _EVENTS)]:
        v = np.array([_by_definition(g, definition, "contacts_per_particle") for g in d.main])
        plot_versus_phi(ax, phi, v[:, 0], v[:, 1], label=f"total ({definition})", fmt="s--")
    left.set_ylabel("contacts per particle (per step; shell: per frame)")
    right.set_ylabel("new contacts per particle per step")
    for ax in (left, right):
        ax.legend(fontsize="small", loc="upper left")
    return fig


def _contacts_table(d: Data) -> Table:
    others = (*_INSTANT[1:], *_EVENTS)
    header = ["series", "phi"] + [f"{k} per particle" for k in _KINDS]
    header += [f"{k} pairs per step" for k in _KINDS]
    header += [f"total per particle ({k})" for k in others]

    def cells(g: Group):
        return (
            [pm(*g.scalar(k)) for k in _PER_PARTICLE]
            + [pm(*g.scalar(f"{k}_contacts_per_step")) for k in _KINDS]
            + [pm(*_by_definition(g, k, "contacts_per_particle")) for k in others]
        )

    return header, _rows(d, cells)


FIG9A = Figure(
    "Fig. 9a: contacts",
    "fig9a_contacts.png",
    _draw_contacts,
    _contacts_table,
    lambda d: [
        "Excluded-volume contacts per step (time average after t_discard); attractive if "
        "Theta < Theta_c = 0.11 pi, repulsive otherwise. Per particle = 2 pairs / N. Left: "
        "the contacts present at an instant (per_step: every step a contact lasts; shell: "
        "pairs within d_c + delta in the frames); right: contact events (onset; approach: "
        "the onsets with an approach angle). Fig. 9b gives each definition's f."
    ],
)


def _draw_fractions(d: Data):
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    phi = [g.phi for g in d.main]
    for k in DEFINITIONS:
        v = np.array([_by_definition(g, k, "repulsive_fraction") for g in d.main])
        plot_versus_phi(ax, phi, v[:, 0], v[:, 1], label=rf"{k}, $\Theta_c$")
    for k in SIGN_DEFINITIONS:
        v = np.array([_by_definition(g, k, _SIGN) for g in d.main])
        if np.isfinite(v[:, 0]).any():  # summaries made before the sign classification lack it
            plot_versus_phi(ax, phi, v[:, 0], v[:, 1], label=f"{k}, sign of $U_r$", fmt="s--")
    ax.set_ylabel(r"$f$ (repulsive / total)")
    ax.legend(fontsize="small", loc="lower right")
    return fig


def _fractions_table(d: Data) -> Table:
    header = ["series", "phi"] + [f"f ({k}, Theta_c)" for k in DEFINITIONS]
    header += [f"f ({k}, sign)" for k in SIGN_DEFINITIONS]

    def cells(g: Group):
        return [pm(*_by_definition(g, k, "repulsive_fraction")) for k in DEFINITIONS] + [
            pm(*_by_definition(g, k, _SIGN)) for k in SIGN_DEFINITIONS
        ]

    return header, _rows(d, cells)


def _fractions_notes(d: Data) -> list[str]:
    notes = [
        "f = repulsive / total under each definition of a contact: by Theta_c = 0.11 pi "
        "(solid), and by the pair's own sign (dashed): repulsive where the exact isolated-pair "
        "U_r(R, Theta) >= 0 at the contact's separation and angle (onset: at its start; shell: "
        "in the frame; approach: when last 4a apart). per_step has no sign: its contacts keep "
        "no R per step. docs/contacts.md discusses them."
    ]
    missing = _missing_sign(d)
    if missing:
        names = ", ".join(g.names for g in missing)
        notes.append(
            f"No sign classification for {names}: analysed before it (n/a); "
            "`dipsim sweep --analyze-only` adds it where the trajectories are kept."
        )
    return notes


FIG9B = Figure(
    "Fig. 9b: fraction of repulsive contacts",
    "fig9b_repulsive_fraction.png",
    _draw_fractions,
    _fractions_table,
    _fractions_notes,
)


def _draw_contact_angles(d: Data):
    chosen = [g for g in spread(d.main, 5) if "contact_angle_per_step" in g.results[0].curves]
    panels = [("per_step", "every step a contact lasts"), ("onset", "at onset")]
    if chosen and all("contact_angle_approach" in r.curves for g in chosen for r in g.results):
        panels.append(("approach", "at approach"))  # analyses before it have no such curve
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.2), sharey=True)
    for ax, (kind, title) in zip(axes, panels, strict=True):
        edges = chosen[0].results[0].curves["contact_angle_edges"] if chosen else ANGLE_EDGES
        curves = {rf"$\phi = {g.phi:.3g}$": g.curve(f"contact_angle_{kind}") for g in chosen}
        plot_contact_angles(ax, edges, curves, THETA_C)
        ax.set_title(f"P(Theta), {title}", fontsize="medium")
    return fig


def _theta_c_table(d: Data) -> Table:
    def cells(g: Group):
        return [
            pm(*_by_definition(g, "per_step", "repulsive_fraction_by_theta_c", q))
            for q in THETA_C_FRACTIONS
        ]

    header = ["series", "phi"] + [f"f per step, Theta_c = {q} pi" for q in THETA_C_FRACTIONS]
    return header, _rows(d, cells)


FIG9C = Figure(
    "Fig. 9c: contact angles and definitions",
    "fig9c_contact_angles.png",
    _draw_contact_angles,
    _theta_c_table,
    lambda d: [
        "P(Theta) of excluded-volume contacts (density over [0, pi/2]; sin Theta would be "
        "isotropic), dashed: Theta_c = 0.11 pi, for the definitions of a contact of Fig. 9b: "
        "every step a contact lasts (per_step, Fig. 9a), each contact event at its onset, "
        "and each contact event by the angle of its pair when last 4a apart before it "
        "(approach; contact_approach_distance); shell (pairs within R < d_c + delta in the "
        "frames; contact_shell_delta) has no panel. The table: f per step at other Theta_c. "
        "docs/contacts.md discusses them."
    ],
)


# --- fig. 10 ------------------------------------------------------------------------------


def _changeover(d: Data) -> float:
    return changeover_distance(equator_pole_ratio(d.radial_velocity, d.mechanism))


def _draw_pair(d: Data):
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    plot_pair_radial_velocity(ax, radial_velocity_curves(d.mechanism, d.radial_velocity))
    return fig


def _pair_velocity_table(d: Data) -> Table:
    c = radial_velocity_curves(d.mechanism, d.radial_velocity)
    rows = [
        [f"{R:g}", f"{u[0]:.5g}", f"{u[-1]:.5g}", f"{u[-1] / abs(u[0]):.4g}"]
        for R, u in zip(c.separations, c.u_r, strict=True)
    ]
    return ["R (a)", "U_r(0) (U0)", "U_r(pi/2) (U0)", "U_r(pi/2) / abs(U_r(0))"], rows


FIG10A = Figure(
    "Fig. 10a: pair radial velocity U_r(Theta)",
    "fig10a_radial_velocity.png",
    _draw_pair,
    _pair_velocity_table,
    lambda d: [
        f"Mechanism {d.mechanism!r}, from `dipsim.radial_velocity` = 2 (A cos^2 Theta + B).",
        f"Changeover distance (ratio = 1): R = {pm(_changeover(d), digits=6)} a.",
    ],
)


def _changeover_line(ax, d: Data):
    r_c = _changeover(d)
    if np.isfinite(r_c):
        ax.axhline(r_c, color="k", ls="--", lw=1, label=f"changeover R = {r_c:.3g} a")
        ax.legend(fontsize="small")


def _min_separation_notes(d: Data) -> list[str]:
    r_c = _changeover(d)
    line = (
        f" Dashed: changeover distance R = {r_c:.4g} a (fig. 10a)."
        if np.isfinite(r_c)
        else " No changeover line: the ratio never crosses 1."
    )
    return [
        "Per particle the distance to its nearest neighbour, averaged over particles and time."
        + line
    ]


FIG10B = versus_phi(
    "Fig. 10b: time-averaged minimum separation",
    "fig10b_min_separation.png",
    [("min_separation", "minimum separation")],
    r"$\langle R_{\min}\rangle$ $(a)$",
    "a",
    _min_separation_notes,
    extra=_changeover_line,
)

# --- the particle stress (issue #23, docs/stress.md) ----------------------------------------

_STRESS_LABELS = {
    "total": "total",
    "icep_moment": "ICEP moments",
    "dep_moment": "DEP moments",
    "dep_virial": "DEP force virial",
    "contact": "contacts",
}


def _stress_notes(d: Data) -> list[str]:
    return [
        "Sigma^p = (1/V) sum of the sphere moments (stresslet with the slip term + pressure "
        "moment) - (1/V) sum of the pair-force virials, units eps E0^2 (docs/model.md §3.4); "
        "the field (Maxwell) stress is not included. Each mean with its blocked error; "
        "total = the sum at the frames that carry the moments."
    ]


def _stress_figure(title, image, name, symbol) -> Figure:
    return versus_phi(
        title,
        image,
        [(("stress", c, name), label) for c, label in _STRESS_LABELS.items()],
        symbol + r" $(\epsilon E_0^2)$",
        "eps E0^2",
        _stress_notes,
    )


STRESS_PRESSURE = _stress_figure(
    "Particle pressure by contribution", "stress_pressure.png", "pressure", r"$\Pi$"
)
STRESS_NORMAL = _stress_figure(
    "Normal stress difference by contribution",
    "stress_normal_difference.png",
    "normal_stress_difference",
    r"$N = \Sigma_{zz} - (\Sigma_{xx} + \Sigma_{yy})/2$",
)


def _dilute_ratio(g: Group, name: str) -> tuple[float, float]:
    """N of a contribution over the lone spheres' n S0 (3/2)(2/3 + 1/3) = 9 pi n."""
    value, error = g.scalar("stress", name, "normal_stress_difference")
    scale = 9.0 * np.pi * 3.0 * g.phi / (4.0 * np.pi)
    return value / scale, error / scale


def _draw_dilute_ratio(d: Data):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    phi = [g.phi for g in d.main]
    for name in ("total", "icep_moment"):
        values = np.array([_dilute_ratio(g, name) for g in d.main])
        plot_versus_phi(ax, phi, values[:, 0], values[:, 1], label=_STRESS_LABELS[name])
    ax.axhline(1.0, color="k", ls=":", lw=1, label=r"lone spheres, $9\pi n$")
    ax.set_ylabel(r"$N / (9 \pi n)$")
    ax.legend(fontsize="small")
    return fig


def _dilute_ratio_table(d: Data) -> Table:
    header = ["series", "phi", "N/(9 pi n) total", "N/(9 pi n) ICEP moments"]
    return header, _rows(
        d, lambda g: [pm(*_dilute_ratio(g, "total")), pm(*_dilute_ratio(g, "icep_moment"))]
    )


STRESS_DILUTE = Figure(
    "Normal stress difference over the lone spheres' 9 pi n",
    "stress_dilute_ratio.png",
    _draw_dilute_ratio,
    _dilute_ratio_table,
    lambda d: [
        "n S0 = 9 pi n (ee - I/3) eps E0^2 is the stress of lone ICEP spheres (n = 3 phi/4 pi "
        "a^-3): the ratio -> 1 as phi -> 0; its departure is the interactions' share."
    ],
)

FIGURES = (FIG1, FIG2A, FIG2B, FIG5, FIG6A, FIG6B, FIG9A, FIG9B, FIG9C, FIG10A, FIG10B)
FIGURES += (STRESS_PRESSURE, STRESS_NORMAL, STRESS_DILUTE)
