"""Every dipsim figure (matplotlib, Agg backend). Functions draw on a given Axes and return it.

Grouped by topic; each group's functions take plain arrays (no analysis objects), so the
report and the analyses share them.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# ---------------------------------------------------------------------------------------------
# Analyses of one run (dipsim.analysis; `dipsim analyze`)
# ---------------------------------------------------------------------------------------------

_AXES = ("x", "y", "z")


def plot_msd(ax, lag_time, msd, window=None):
    """Log-log MSD per axis (lag_time (T,), msd (T, 3)) with t and t^2 guides, window shaded."""
    lag_time = np.asarray(lag_time)
    msd = np.asarray(msd)
    t = lag_time[1:]
    for a, name in enumerate(_AXES):
        ax.loglog(t, msd[1:, a], label=f"MSD$_{name}$")
    ref = msd[1, :].mean()
    ax.loglog(t, ref * (t / t[0]) ** 2, "k:", lw=1, label=r"$\propto t^2$")
    mid = len(t) // 2
    ax.loglog(t, msd[1 + mid, :].mean() * t / t[mid], "k--", lw=1, label=r"$\propto t$")
    ax.set_ylim(0.5 * msd[1:].min(), 2.0 * msd[1:].max())
    if window is not None:
        ax.axvspan(*window, color="0.9", zorder=0, label="diffusive window")
    ax.set_xlabel(r"$t$ $(a/U_0)$")
    ax.set_ylabel(r"MSD $(a^2)$")
    ax.legend(fontsize="small")
    return ax


def plot_pair_distribution(ax, r_edges, z_edges, p, vmax=None):
    """p(r, z) (shape (n_r, n_z)) as a colour map, mirrored to negative r, probe at the origin."""
    p = np.asarray(p)
    r_edges = np.asarray(r_edges)
    full = np.concatenate([p[::-1], p], axis=0)
    x_edges = np.concatenate([-r_edges[:0:-1], r_edges])
    mesh = ax.pcolormesh(x_edges, z_edges, full.T, shading="flat", cmap="viridis", vmax=vmax)
    ax.add_patch(plt.Circle((0, 0), 1.0, color="w"))
    ax.set_aspect("equal")
    ax.set_xlabel(r"$r$ $(a)$")
    ax.set_ylabel(r"$z$ $(a)$")
    ax.figure.colorbar(mesh, ax=ax, label=r"$p(r, z)$")
    return ax


def plot_occupancy(ax, n, p, poisson, mean_count):
    """Occupancy distribution P(N) with the Poisson law of the same mean."""
    ax.plot(n, p, "o-", ms=3, label="simulation")
    ax.plot(n, poisson, "k--", label="Poisson")
    ax.set_xlabel(r"$N$")
    ax.set_ylabel(r"$P(N)$")
    ax.set_title(rf"$\langle N\rangle = {mean_count:g}$")
    ax.legend(fontsize="small")
    return ax


def plot_number_fluctuations(ax, mean_counts, sigma, sigma_error, exponent, prefactor):
    """sigma_N versus <N> (log-log) with the fitted power law and the Poisson sqrt(<N>)."""
    m = np.asarray(mean_counts)
    ax.errorbar(m, sigma, yerr=sigma_error, fmt="o", ms=3, label="simulation")
    ax.loglog(
        m,
        prefactor * m**exponent,
        "C1-",
        label=rf"fit $\propto\langle N\rangle^{{{exponent:.3f}}}$",
    )
    ax.loglog(m, np.sqrt(m), "k--", label=r"Poisson $\langle N\rangle^{1/2}$")
    ax.set_xlabel(r"$\langle N\rangle$")
    ax.set_ylabel(r"$\sigma_N$")
    ax.legend(fontsize="small")
    return ax


def save_figure(fig, path) -> None:
    """Write a figure as PNG and close it."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# Pair dynamics (dipsim.pair.table; `dipsim pair`): paper Fig. 10a
# ---------------------------------------------------------------------------------------------


def plot_pair_radial_velocity(ax, curves):
    """U_r(Theta) of a pair for each separation, inset U_r(pi/2)/|U_r(0)| versus r - 2 (log),
    from `pair.table.RadialVelocityCurves` (U0 against Theta and r in a)."""
    radial_velocity, ratio_r, ratio = curves.u_r, curves.ratio_r, curves.ratio
    theta = curves.theta
    for r, u in zip(curves.separations, np.asarray(radial_velocity), strict=True):
        ax.plot(theta, u, label=f"$r = {r:g}a$")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlim(0.0, np.pi / 2)
    ax.set_xticks([0, np.pi / 8, np.pi / 4, 3 * np.pi / 8, np.pi / 2])
    ax.set_xticklabels(["0", r"$\pi/8$", r"$\pi/4$", r"$3\pi/8$", r"$\pi/2$"])
    ax.set_xlabel(r"$\Theta$")
    ax.set_ylabel(r"$U_r$ $(U_0)$")
    low, high = float(np.min(radial_velocity)), float(np.max(radial_velocity))
    ax.set_ylim(low - 0.05 * (high - low), high + 0.9 * (high - low))  # room for the inset
    ax.legend(fontsize="small", loc="upper right")
    inset = ax.inset_axes([0.1, 0.62, 0.4, 0.33])
    inset.semilogx(np.asarray(ratio_r) - 2.0, ratio, "k-")
    inset.axhline(0.0, color="k", lw=0.5)
    inset.set_xlabel(r"$(r - 2a)/a$", fontsize="small")
    inset.set_ylabel(r"$U_r(\pi/2)/|U_r(0)|$", fontsize="small")
    inset.tick_params(labelsize="x-small")
    return ax


def write_pair_radial_velocity_figure(path, curves):
    """Draw :func:`plot_pair_radial_velocity` on a new figure and save it as PNG."""
    fig = plt.figure(figsize=(6.0, 4.5))
    plot_pair_radial_velocity(fig.add_subplot(), curves)
    save_figure(fig, path)


# ------------------------------------------------------------------------- end pair dynamics


# ---------------------------------------------------------------------------------------------
# Snapshots and sweep figures (dipsim render, dipsim report; owner: sweep branch)
# ---------------------------------------------------------------------------------------------

_BOX_EDGES = [
    (a, b)
    for a in np.ndindex(2, 2, 2)
    for b in np.ndindex(2, 2, 2)
    if a < b and sum(p != q for p, q in zip(a, b, strict=True)) == 1
]


def sphere_marker_area(ax, box_length: float, radius: float = 1.0) -> float:
    """Scatter marker area (points^2) of a sphere of ``radius`` on an orthographic 3D Axes.

    Projects a segment of one diameter, lying in the screen plane through the box centre, to
    display coordinates (so call it after the limits and the view are set).
    """
    from mpl_toolkits.mplot3d import proj3d

    azim = np.radians(ax.azim)
    right = np.array([-np.sin(azim), np.cos(azim), 0.0])
    ends = np.array([-radius * right, radius * right]).T
    xs, ys, _ = proj3d.proj_transform(*ends, ax.get_proj())
    pix = ax.transData.transform(np.column_stack([xs, ys]))
    diameter = np.hypot(*(pix[1] - pix[0])) * 72.0 / ax.figure.dpi
    return float(diameter**2)


def plot_snapshot(ax, positions, box_length, values, label, cmap="viridis", vmin=None, vmax=None):
    """Spheres (radius a, to scale) of one frame on an orthographic 3D Axes, coloured by
    ``values`` (N,), with the box outline and an arrow for the field E0 along z.
    ``positions`` (N, 3) in [-L/2, L/2).

    Returns the scatter artist (its offsets and colours can be updated for a movie).
    """
    x = np.asarray(positions, np.float64)
    h = 0.5 * box_length
    ax.set_proj_type("ortho")
    ax.set_box_aspect((1, 1, 1))
    for lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        lim(-h, h)
    for a, b in _BOX_EDGES:
        seg = np.array([a, b], np.float64).T * box_length - h
        ax.plot(*seg, color="0.4", lw=0.8)
    # z projects onto the screen vertical in mplot3d, so the field arrow is a vertical 2D arrow
    ax.annotate(
        "", xy=(0.0, 0.75), xytext=(0.0, 0.4), xycoords="axes fraction",
        arrowprops={"arrowstyle": "-|>", "lw": 2, "color": "k"},
    )  # fmt: skip
    ax.text2D(0.0, 0.78, r"$\mathbf{E}_0$", transform=ax.transAxes, ha="center")
    ax.set_xlabel(r"$x$ $(a)$")
    ax.set_ylabel(r"$y$ $(a)$")
    ax.set_zlabel(r"$z$ $(a)$")
    sc = ax.scatter(
        x[:, 0], x[:, 1], x[:, 2], c=values, cmap=cmap, vmin=vmin, vmax=vmax,
        edgecolors="k", linewidths=0.2, depthshade=True,
    )  # fmt: skip
    ax.figure.colorbar(sc, ax=ax, shrink=0.6, pad=0.16, label=label)
    ax.figure.canvas.draw()  # the final layout fixes the display scale
    sc.set_sizes([sphere_marker_area(ax, box_length)])
    return sc


def plot_versus_phi(ax, phi, value, error=None, label=None, ylabel=None, hollow=None, **style):
    """One quantity against the volume fraction, with error bars (nan points are left out);
    points where ``hollow`` is True are drawn as open markers (values that are not what they
    claim to be, e.g. a diffusivity without a diffusive window)."""
    phi, value = np.asarray(phi, np.float64), np.asarray(value, np.float64)
    err = None if error is None else np.asarray(error, np.float64)
    ok = np.isfinite(value)
    style = {"fmt": "o-", "ms": 4, "capsize": 2} | style
    line = ax.errorbar(
        phi[ok], value[ok], yerr=None if err is None else err[ok], label=label, **style
    )
    if hollow is not None and np.any(open_ := ok & np.asarray(hollow, bool)):
        colour = line.lines[0].get_color()
        ax.plot(
            phi[open_], value[open_], "o", ms=style["ms"] + 1, mfc="white", mec=colour, zorder=3
        )
    ax.set_xlabel(r"$\phi$")
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    return ax


def plot_stress_contributions(ax, names, values, errors):
    """Grouped bars of Sigma_xx, Sigma_yy, Sigma_zz, N and Pi (columns of values (C, 5), with
    errors) for each contribution ``names`` (C), units eps E0^2."""
    values, errors = np.asarray(values, np.float64), np.asarray(errors, np.float64)
    labels = [r"$\Sigma_{xx}$", r"$\Sigma_{yy}$", r"$\Sigma_{zz}$", r"$N$", r"$\Pi$"]
    width = 0.8 / max(len(names), 1)
    for c, name in enumerate(names):
        where = np.arange(len(labels)) + (c - 0.5 * (len(names) - 1)) * width
        ax.bar(where, values[c], width, yerr=errors[c], capsize=2, label=name.replace("_", " "))
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xticks(np.arange(len(labels)), labels)
    ax.set_ylabel(r"particle stress $(\epsilon E_0^2)$")
    ax.legend(fontsize="small")
    return ax


def plot_contact_angles(ax, edges, curves: dict, theta_c: float):
    """P(Theta) of contacts ({label: density on edges}) in units of pi, with the isotropic
    sin Theta and the attractive/repulsive threshold Theta_c."""
    centre = 0.5 * (edges[1:] + edges[:-1])
    for label, density in curves.items():
        ax.step(edges[:-1] / np.pi, density, where="post", label=label.replace("_", " "))
    ax.plot(centre / np.pi, np.sin(centre), "k:", label=r"isotropic ($\sin\Theta$)")
    ax.axvline(theta_c / np.pi, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel(r"$\Theta / \pi$")
    ax.set_ylabel(r"$P(\Theta)$")
    ax.set_xlim(0, 0.5)
    ax.legend(fontsize="small")
    return ax


def plot_occupancy_curves(ax, curves, mean_count):
    """P(N) of several runs (``curves``: (label, N, P(N)) each) with the Poisson law."""
    from scipy.stats import poisson

    top = 0
    for label, n, p in curves:
        ax.plot(n, p, "o-", ms=3, label=label)
        top = max(top, len(n))
    n = np.arange(top)
    ax.plot(n, poisson.pmf(n, mean_count), "k--", label="Poisson")
    ax.set_xlabel(r"$N$")
    ax.set_ylabel(r"$P(N)$")
    ax.set_title(rf"$\langle N\rangle = {mean_count:g}$")
    ax.legend(fontsize="small")
    return ax


# ---------------------------------------------------------------------------- end sweep figures
