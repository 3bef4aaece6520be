"""Per-scenario metrics and the printed tables.

Definitions (all over the whole run, from t = 0):

* ``pos_err_mm``: largest distance of the body origin from its reference (standing pose or
  the walking reference moving at the commanded speed);
* ``ori_err_deg``: largest angle between the body orientation and its reference;
* ``slip_mm``: total foot slip, the tangential speed of each stance foot's material point at
  its MuJoCo contact point integrated over the time it is in stance (rolling of the sphere
  does not count), summed over the feet; ``slip_foot_mm`` the largest single foot's share;
* ``util_cmd``: largest friction utilisation the node reported for a stance foot (of the
  usable cone mu * s, s = friction_safety; > 1: outside it; "pull" in the tables: the node's
  cap of 1000, a commanded normal force <= 0, i.e. the ground asked to pull on the foot);
* ``util_real``: largest |F_t| / (mu F_n) of MuJoCo's realised contact forces with the true
  mu (1 = sliding; feet below 0.2 N normal force are left out);
* ``ferr_mean_N`` / ``ferr_max_N`` / ``ferr_p99_N``: |F_realised - F_commanded| per stance
  foot per step, mean / max / 99th percentile, over the steps where the foot is in stance
  and touching;
* ``misses``: lockstep: steps whose answer did not arrive within the timeout (0.5 s, the
  state re-sent every 20 ms meanwhile; the previous forces were applied); real time: steps
  whose newest answer was more than ``realtime_max_lag`` (5) steps old, plus steps that
  ended more than one period late (the simulator could not keep up; its schedule restarts);
  ``overruns``: the node's own loop overruns (from its final log line; ``node_ticks`` its
  ticks), shown with their share of the node's periods (see ``TIMING_NOTES``);
* ``fell``: the body touched the ground, tilted past 45 deg or sank below half its height;
* ``fast`` / ``solved`` / ``degraded`` / ``timeout``: steps per node status (``timeout``: the
  node's solver hit its per-tick time budget, 500 us, and the fallback forces were sent: the
  allocator's own deadline misses).
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

UTIL_CAP = 1000.0  # helicoid-qp UTILIZATION_CAP: reported when a commanded normal force <= 0

STATUS = {0: "fast", 1: "solved", 2: "degraded", 3: "timeout", 4: "input_timeout",
          5: "no_input", 6: "rejected", 7: "solver_failed"}


def summarise(rec, dt: float, fell: bool, wall_s: float, node_stats: Optional[Dict] = None,
              mode: str = "lockstep") -> Dict[str, float]:
    stance = rec.stance
    slip_per_foot = (rec.slip_speed * stance).sum(axis=0) * dt * 1e3
    ok = rec.real_ok
    err = np.linalg.norm(rec.f_real - rec.f_cmd, axis=2)[ok]
    util_cmd = rec.util_cmd[stance]
    res_f = np.linalg.norm(rec.residual_f, axis=1)
    res_t = np.linalg.norm(rec.residual_t, axis=1)
    counts = {name: int(np.sum(rec.status == code)) for code, name in STATUS.items()}
    misses = int(rec.missed.sum()) + (int(rec.overrun.sum()) if mode == "realtime" else 0)
    n = len(rec.t)
    out = {
        "sim_s": float(n * dt),
        "pos_err_mm": float(np.linalg.norm(rec.pos_err, axis=1).max() * 1e3) if n else math.nan,
        "ori_err_deg": float(rec.ori_err.max()) if n else math.nan,
        "slip_mm": float(slip_per_foot.sum()),
        "slip_foot_mm": float(slip_per_foot.max()),
        "util_cmd": float(util_cmd.max()) if util_cmd.size else 0.0,
        "util_real": float(rec.util_real.max()) if n else 0.0,
        "ferr_mean_N": float(err.mean()) if err.size else 0.0,
        "ferr_p99_N": float(np.percentile(err, 99)) if err.size else 0.0,
        "ferr_max_N": float(err.max()) if err.size else 0.0,
        "residual_N": float(res_f.max()) if n else 0.0,
        "residual_Nm": float(res_t.max()) if n else 0.0,
        "misses": misses,
        "overruns": int((node_stats or {}).get("overruns", -1)),
        "node_ticks": int((node_stats or {}).get("ticks", -1)),
        "fell": int(bool(fell)),
        "lag_mean": float(rec.lag.mean()) if n else 0.0,
        "wait_ms": float(rec.wait_s.mean() * 1e3) if n else 0.0,
        "wall_s": float(wall_s),
    }
    out.update(counts)
    return out


COLUMNS = [
    ("pos_err_mm", "pos err mm", "{:.1f}"),
    ("ori_err_deg", "ori err deg", "{:.2f}"),
    ("slip_mm", "slip mm", "{:.2f}"),
    ("slip_foot_mm", "worst foot mm", "{:.2f}"),
    ("util_cmd", "max util", "{:.2f}"),
    ("util_real", "real util", "{:.2f}"),
    ("ferr_mean_N", "F err mean N", "{:.3f}"),
    ("ferr_p99_N", "F err p99 N", "{:.2f}"),
    ("ferr_max_N", "F err max N", "{:.2f}"),
    ("misses", "misses", "{:d}"),
    ("overruns", "node overruns", "{:d}"),
    ("fell", "falls", "{:d}"),
]


def _fmt(fmt: str, v) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "-"
    if isinstance(v, float) and v >= UTIL_CAP:
        return "pull"  # the node's utilisation cap: a commanded normal force <= 0
    if fmt.endswith("d}"):
        v = int(v)
        return "-" if v < 0 else fmt.format(v)
    return fmt.format(v)


def _table(header: List[str], rows: List[List[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths))) + " |"
    sep = "|" + "|".join(("-" * (w + 1) + ":") if i else ("-" * (w + 2)) for i, w in enumerate(widths)) + "|"
    return "\n".join([line(header), sep] + [line(r) for r in rows])


def _overruns(r: Dict[str, float]) -> str:
    """The node's overruns with their share of its ticks: "510 (1.2 %)"."""
    over, ticks = int(r.get("overruns", -1)), int(r.get("node_ticks", -1))
    if over < 0:
        return "-"
    if ticks <= 0:
        return str(over)
    return f"{over} ({100.0 * over / (ticks + over):.1f} %)"


def summary_table(results: Dict[str, Dict[str, float]]) -> str:
    """One row per scenario (Markdown table)."""
    header = ["scenario"] + [c[1] for c in COLUMNS] + ["steps fast/solved/degraded/timeout"]
    rows = []
    for name, r in results.items():
        rows.append([name] + [_overruns(r) if k == "overruns" else _fmt(f, r[k]) for k, _, f in COLUMNS] +
                    [f"{r['fast']}/{r['solved']}/{r['degraded']}/{r['timeout']}"])
    return _table(header, rows)


#: What the timing columns mean, printed under the tables (demo, run_scenario.sh).
TIMING_NOTES = """\
Timing columns (lockstep):
- node overruns: periods of the node's 1 kHz loop that it missed and skipped (count and
  share of its periods). The node runs free at 1 kHz beside the simulator, which waits for
  the answer to each state, so an overrun only delays an answer by a period: the physics,
  slip and forces do not change. On the 2-core development machine, with the simulator and
  rclpy taking most of a core and no real-time priority (realtime.priority 0), 1-5 % is
  normal, and other work raises it (8.8 % while other builds ran, load average 5-7); a
  quiet machine or realtime.priority > 0 (SCHED_FIFO) brings it under 1 %.
- misses: steps whose answer did not come within 0.5 s (the previous forces were applied);
  they fail --check and should be 0. Late answers re-asked (in the per-run lines): steps whose
  answer was not back within 20 ms, so the same state was sent again under a new sequence
  number. They change nothing: none on a quiet machine, tens to a few hundred per run under
  load (130 in 20 s of tripod walking on the 2-core machine while other builds ran).
"""


COMPARE = [
    ("slip_mm", "slip mm", "{:.2f}"),
    ("slip_foot_mm", "worst foot mm", "{:.2f}"),
    ("util_cmd", "max util", "{:.2f}"),
    ("ferr_mean_N", "F err mean N", "{:.3f}"),
    ("ferr_max_N", "F err max N", "{:.2f}"),
    ("pos_err_mm", "pos err mm", "{:.1f}"),
    ("fell", "falls", "{:d}"),
]


def comparison_table(cones: Dict[str, Dict], eq: Dict[str, Dict]) -> str:
    """Side by side: with the friction-cone stage | equilibrating forces only."""
    header = ["scenario"]
    for _, h, _ in COMPARE:
        header += [f"{h} cones", f"{h} eq-only"]
    rows = []
    for name in cones:
        if name not in eq:
            continue
        row = [name]
        for k, _, f in COMPARE:
            row += [_fmt(f, cones[name][k]), _fmt(f, eq[name][k])]
        rows.append(row)
    return _table(header, rows)
