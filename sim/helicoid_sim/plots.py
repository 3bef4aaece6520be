"""PNG plots (matplotlib, headless Agg backend).

Axes are set by the typical values, not by single spikes: values beyond a panel's range are
drawn as markers on its edge (and counted in the legend), so that a few ticks of pulling
feet or a residual of 4 N do not flatten the rest of the run into a line."""

from __future__ import annotations

import os
from typing import Dict, Tuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from .metrics import UTIL_CAP  # noqa: E402
from .model import LEGS  # noqa: E402

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
UTIL_TOP = 1.6  # friction-utilisation axis: 0 .. UTIL_TOP, the cone edge at 1
RESIDUAL_FLOOR = 1e-9  # residual axis (log): smaller values (rounding, ~1e-15) drawn here
OUTSIDE = dict(loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0, fontsize=8)  # legends


def _every(rec, n_max: int = 4000) -> slice:
    return slice(None, None, max(1, len(rec.t) // n_max))


def _robust_range(values: np.ndarray, include_zero: bool = True) -> Tuple[float, float]:
    """A y range holding all but the outermost 0.1 % of `values` (NaN ignored), padded."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return (-1.0, 1.0)
    lo, hi = np.percentile(v, [0.1, 99.9])
    if include_zero:
        lo, hi = min(lo, 0.0), max(hi, 0.0)
    pad = 0.12 * max(hi - lo, 1e-6)
    return (lo - pad, hi + pad)


def _edge_markers(ax, t, y, lo, hi, color, **kw) -> int:
    """Markers on the top/bottom edge of [lo, hi] where y leaves it; returns how many."""
    above, below = y > hi, y < lo
    if above.any():
        ax.plot(t[above], np.full(above.sum(), hi), ls="none", marker="^", color=color, ms=5, clip_on=False, **kw)
    if below.any():
        ax.plot(t[below], np.full(below.sum(), lo), ls="none", marker="v", color=color, ms=5, clip_on=False, **kw)
    return int(above.sum() + below.sum())


def _normal_panel(ax, rec, s) -> None:
    """Commanded normal forces (solid, the node's answer) and MuJoCo's realised ones
    (dotted, thinner), per leg colour; the range from the commanded ones."""
    cmd = np.where(rec.stance, rec.normal_cmd, np.nan)
    real = np.where(rec.real_ok, rec.normal_real, np.nan)
    lo, hi = _robust_range(cmd)
    beyond = 0
    for i, leg in enumerate(LEGS):
        c = COLORS[i]
        ax.plot(rec.t[s], real[s, i], color=c, lw=0.9, ls=":", alpha=0.9)
        ax.plot(rec.t[s], cmd[s, i], color=c, lw=1.3)
        beyond += _edge_markers(ax, rec.t, cmd[:, i], lo, hi, c)
    ax.set_ylim(lo, hi)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_ylabel("normal force N")
    handles = [Line2D([], [], color=COLORS[i], lw=2, label=leg) for i, leg in enumerate(LEGS)]
    real_out = int(np.sum(np.isfinite(real) & ((real > hi) | (real < lo))))
    real_label = "realised (MuJoCo)" + (f"\n{real_out} foot-steps beyond the axis,\nup to {np.nanmax(real):.0f} N"
                                        if real_out else "")
    handles += [Line2D([], [], color="k", lw=1.3, label="commanded (node)"),
                Line2D([], [], color="k", lw=0.9, ls=":", label=real_label)]
    if beyond:
        handles.append(Line2D([], [], color="k", ls="none", marker="^",
                              label=f"commanded beyond the axis\n({beyond} foot-steps, "
                                    f"{np.nanmin(cmd):.0f} .. {np.nanmax(cmd):.0f} N)"))
    ax.legend(handles=handles, **OUTSIDE)


def _util_panel(ax, rec, s) -> None:
    """Commanded friction utilisation on a fixed 0 .. UTIL_TOP axis, the cone edge at 1:
    values beyond the axis as triangles on the top edge, pulling feet (commanded normal force
    <= 0, reported as the cap) as crosses on it."""
    stance = rec.stance
    util = np.where(stance, rec.util_cmd, np.nan)
    pull = stance & ((rec.util_cmd >= UTIL_CAP) | (rec.normal_cmd <= 0.0))
    top = UTIL_TOP * 0.985  # the row of "beyond the axis" triangles
    pull_row = 1.0 + 0.75 * (UTIL_TOP - 1.0)  # the row of pulling crosses
    ax.axhspan(1.0, UTIL_TOP, color="tab:red", alpha=0.06, lw=0)
    ax.axhline(1.0, color="k", lw=0.9, ls="--")
    n_out = n_pull = 0
    for i in range(len(LEGS)):
        c = COLORS[i]
        ui = np.where(pull[:, i], np.nan, util[:, i])
        ax.plot(rec.t[s], np.minimum(ui[s], top), color=c, lw=1)
        over = np.isfinite(ui) & (ui > UTIL_TOP)
        if over.any():
            ax.plot(rec.t[over], np.full(over.sum(), top), ls="none", marker="^", ms=5, color=c)
            n_out += int(over.sum())
        if pull[:, i].any():
            ax.plot(rec.t[pull[:, i]], np.full(pull[:, i].sum(), pull_row), ls="none", marker="X", ms=9,
                    mec="k", mew=0.6, color=c)
            n_pull += int(pull[:, i].sum())
    ax.set_ylim(0.0, UTIL_TOP)
    ax.set_ylabel("friction utilisation\n(commanded, of mu s)")
    handles = [Line2D([], [], color="k", lw=0.9, ls="--", label="cone edge (1);\nabove: outside the cone")]
    outside = np.isfinite(util) & ~pull & (util > 1.0 + 1e-6)
    if outside.any():
        handles.append(Line2D([], [], color="k", ls="none", label=f"outside: {int(outside.sum())} foot-steps,\n"
                                                                  f"max {np.nanmax(np.where(outside, util, np.nan)):.2f}"))
    if n_out:
        handles.append(Line2D([], [], color="k", ls="none", marker="^", label=f"beyond {UTIL_TOP} ({n_out} foot-steps)"))
    if n_pull:
        handles.append(Line2D([], [], color="0.5", mec="k", mew=0.6, ls="none", marker="X", ms=9,
                              label=f"pulling: commanded normal <= 0\n({n_pull} foot-steps)"))
    ax.legend(handles=handles, **OUTSIDE)


def _residual_panel(ax, rec, s) -> None:
    """|w - G F| (force, torque) on a log axis from RESIDUAL_FLOOR up."""
    rf = np.linalg.norm(rec.residual_f, axis=1)
    rt = np.linalg.norm(rec.residual_t, axis=1)
    top = max(1e-3, float(np.nanmax(np.concatenate([rf, rt, [0.0]]))) * 3.0)
    for v, c, label in ((rf, "k", "|residual force| N"), (rt, "tab:red", "|residual torque| N m")):
        ax.plot(rec.t[s], np.maximum(v[s], RESIDUAL_FLOOR), color=c, lw=1, label=label)
        # single-tick spikes the thinned line may skip
        big = v > 1e-6
        if big.any():
            ax.plot(rec.t[big], v[big], ls="none", marker=".", ms=3, color=c)
    ax.set_yscale("log")
    ax.set_ylim(RESIDUAL_FLOOR * 0.5, top)
    ax.set_ylabel(f"wrench residual\n(w - G F; floor {RESIDUAL_FLOOR:g})")
    ax.legend(**OUTSIDE)


def run_plot(rec, dt: float, title: str, path: str) -> str:
    """Per-foot normal force (commanded, and MuJoCo's realised), friction utilisation,
    cumulative slip, the node's wrench residual and the body error, as a PNG at `path`."""
    fig = run_figure(rec, dt, title)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def run_figure(rec, dt: float, title: str):
    """The figure of `run_plot` (five panels, top to bottom), not saved."""
    s = _every(rec)
    t = rec.t[s]
    fig, ax = plt.subplots(5, 1, figsize=(13, 13), sharex=True)
    _normal_panel(ax[0], rec, s)
    _util_panel(ax[1], rec, s)
    for i, leg in enumerate(LEGS):
        slip = np.cumsum(rec.slip_speed[:, i] * rec.stance[:, i]) * dt * 1e3
        ax[2].plot(t, slip[s], color=COLORS[i], lw=1.2, label=leg)
    ax[2].set_ylabel("cumulative slip mm")
    ax[2].legend(**OUTSIDE)
    _residual_panel(ax[3], rec, s)
    ax[4].plot(t, np.linalg.norm(rec.pos_err, axis=1)[s] * 1e3, color="k", lw=1, label="position error mm")
    ax[4].plot(t, rec.ori_err[s], color="tab:red", lw=1, label="orientation error deg")
    ax[4].set_ylabel("body error")
    ax[4].legend(**OUTSIDE)
    ax[4].set_xlabel("simulated time s")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def comparison_plot(cones: Dict[str, object], eq: Dict[str, object], dt: float, path: str) -> str:
    """Cumulative total slip over time, friction-cone stage vs equilibrating forces only."""
    names = [n for n in cones if n in eq]
    cols = min(3, len(names)) or 1
    rows = (len(names) + cols - 1) // cols or 1
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.4 * rows), squeeze=False)
    for k, name in enumerate(names):
        a = axes[k // cols][k % cols]
        for rec, label, c in ((cones[name], "friction cones", "tab:green"), (eq[name], "equilibrating only", "tab:red")):
            slip = np.cumsum((rec.slip_speed * rec.stance).sum(axis=1)) * dt * 1e3
            a.plot(rec.t, slip, color=c, lw=1.5, label=label)
        a.set_title(name)
        a.set_xlabel("s")
        a.set_ylabel("total slip mm")
        a.legend(fontsize=8)
    for k in range(len(names), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
