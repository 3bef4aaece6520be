"""PNG plots (matplotlib, headless Agg backend)."""

from __future__ import annotations

import os
from typing import Dict, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .model import LEGS  # noqa: E402

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def _every(rec, n_max: int = 4000) -> slice:
    return slice(None, None, max(1, len(rec.t) // n_max))


def run_plot(rec, dt: float, title: str, path: str) -> str:
    """Per-foot normal force (commanded, and MuJoCo's realised dotted), friction
    utilisation, cumulative slip, the node's wrench residual and the body error."""
    s = _every(rec)
    t = rec.t[s]
    fig, ax = plt.subplots(5, 1, figsize=(11, 13), sharex=True)
    for i, leg in enumerate(LEGS):
        c = COLORS[i]
        fn = np.where(rec.stance[:, i], rec.normal_cmd[:, i], np.nan)[s]
        ax[0].plot(t, fn, color=c, lw=1, label=leg)
        real = np.where(rec.real_ok[:, i], rec.normal_real[:, i], np.nan)[s]
        ax[0].plot(t, real, color=c, lw=0.8, ls=":")
        ax[1].plot(t, np.where(rec.stance[:, i], rec.util_cmd[:, i], np.nan)[s], color=c, lw=1, label=leg)
        slip = np.cumsum(rec.slip_speed[:, i] * rec.stance[:, i]) * dt * 1e3
        ax[2].plot(t, slip[s], color=c, lw=1.2, label=leg)
    ax[0].set_ylabel("normal force N\n(dotted: MuJoCo's)")
    ax[0].legend(ncol=6, fontsize=8, loc="upper right")
    ax[1].axhline(1.0, color="k", lw=0.8, ls="--")
    ax[1].set_ylabel("friction utilisation\n(of mu s, commanded)")
    ax[2].set_ylabel("cumulative slip mm")
    ax[2].legend(ncol=6, fontsize=8, loc="upper left")
    ax[3].plot(t, np.linalg.norm(rec.residual_f, axis=1)[s], color="k", lw=1, label="|residual force| N")
    ax[3].plot(t, np.linalg.norm(rec.residual_t, axis=1)[s], color="tab:red", lw=1, label="|residual torque| N m")
    ax[3].set_ylabel("wrench residual\n(w - G F)")
    ax[3].legend(fontsize=8, loc="upper right")
    ax[4].plot(t, np.linalg.norm(rec.pos_err, axis=1)[s] * 1e3, color="k", lw=1, label="position error mm")
    ax[4].plot(t, rec.ori_err[s], color="tab:red", lw=1, label="orientation error deg")
    ax[4].set_ylabel("body error")
    ax[4].legend(fontsize=8, loc="upper right")
    ax[4].set_xlabel("simulated time s")
    fig.suptitle(title)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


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
