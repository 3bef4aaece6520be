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
  cap of 1000, a commanded normal force <= 0, i.e. the ground asked to pull on the foot;
  feet sent normal_max 0 by the load-transfer ramp are left out);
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
* ``step_max_N``: the largest change of a foot's commanded force (vector norm) between two
  consecutive steps, any foot, any step (a lift-off without ramps: the foot's whole share
  at once); ``step_tr_N`` the same within ``TRANSITION_WINDOW_S`` of any foot's touchdown or
  lift-off (the gait transitions);
* ``td_err_N`` / ``lo_err_N``: the largest |F_realised - F_commanded| of any stance foot
  within ``EVENT_WINDOW_S`` (either side) of a touchdown / of a lift-off (a touchdown: a foot
  becomes a stance contact, scheduled and touching; a lift-off: it stops being one);
* ``sat_ms``: time with a motor of a stance leg saturated (MuJoCo's actuator force within
  1e-3 N m of the model's limit), ms; ``sat_any_ms`` with any motor (swing legs' PD too);
  ``tau_util``: the largest commanded torque utilisation of a stance leg,
  max_k |(-J^T F + b)_k| / limit_k before the motor's clip (> 1: the command asked for more
  than the motor has);
* ``slip_td_mm`` / ``slip_lo_mm`` / ``slip_rest_mm``: the total slip split by when it
  happened: within ``SLIP_WINDOW_S`` after any touchdown, within ``SLIP_WINDOW_S`` either
  side of a lift-off (and not after a touchdown), the rest (steady stance: the creep of
  rolling feet, the allocation);
* ``fast`` / ``solved`` / ``degraded`` / ``timeout``: steps per node status (``timeout``: the
  node's solver hit its per-tick time budget, 500 us, and the fallback forces were sent: the
  allocator's own deadline misses).
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional

import numpy as np

UTIL_CAP = 1000.0  # helicoid-qp UTILIZATION_CAP: reported when a commanded normal force <= 0

#: window either side of a gait event for ``step_tr_N`` (s)
TRANSITION_WINDOW_S = 0.15
#: window either side of a touchdown / lift-off for ``td_err_N`` / ``lo_err_N`` (s)
EVENT_WINDOW_S = 0.03
#: window for the slip split (s)
SLIP_WINDOW_S = 0.05


def _events(stance: np.ndarray):
    """Steps at which some foot touches down (becomes a stance contact) and lifts off."""
    if len(stance) < 2:
        return np.zeros(0, int), np.zeros(0, int)
    prev, cur = stance[:-1], stance[1:]
    td = np.nonzero(np.any(cur & ~prev, axis=1))[0] + 1
    lo = np.nonzero(np.any(prev & ~cur, axis=1))[0] + 1
    return td, lo


def _near(n: int, idx: np.ndarray, before: int, after: int) -> np.ndarray:
    """Mask of the n steps within [i - before, i + after] of any i in idx."""
    mark = np.zeros(n + 1, int)
    for i in idx:
        mark[max(i - before, 0)] += 1
        mark[min(i + after + 1, n)] -= 1
    return np.cumsum(mark)[:n] > 0


def transition_metrics(rec, dt: float) -> Dict[str, float]:
    """Force steps, errors around touchdowns and lift-offs, motor saturation, slip split."""
    n = len(rec.t)
    stance = rec.stance
    out: Dict[str, float] = {}
    steps = np.linalg.norm(np.diff(rec.f_cmd, axis=0), axis=2) if n > 1 else np.zeros((0, stance.shape[1]))
    td, lo = _events(stance)
    w_tr = int(round(TRANSITION_WINDOW_S / dt))
    near_tr = _near(n, np.concatenate([td, lo]), w_tr, w_tr)[1:] if n > 1 else np.zeros(0, bool)
    out["step_max_N"] = float(steps.max()) if steps.size else 0.0
    out["step_tr_N"] = float(steps[near_tr].max()) if near_tr.any() else 0.0
    err = np.linalg.norm(rec.f_real - rec.f_cmd, axis=2)
    err = np.where(rec.real_ok, err, 0.0)
    w = int(round(EVENT_WINDOW_S / dt))
    for key, idx in (("td_err_N", td), ("lo_err_N", lo)):
        mask = _near(n, idx, w, w)
        out[key] = float(err[mask].max()) if mask.any() else 0.0
    sat_stance = np.any(rec.saturated & stance, axis=1)
    out["sat_ms"] = float(sat_stance.sum() * dt * 1e3)
    out["sat_any_ms"] = float(np.any(rec.saturated, axis=1).sum() * dt * 1e3)
    tu = rec.tau_util[stance]
    out["tau_util"] = float(tu.max()) if tu.size else 0.0
    ws = int(round(SLIP_WINDOW_S / dt))
    slip_step = (rec.slip_speed * stance).sum(axis=1) * dt * 1e3
    after_td = _near(n, td, 0, ws)
    around_lo = _near(n, lo, ws, ws) & ~after_td
    out["slip_td_mm"] = float(slip_step[after_td].sum())
    out["slip_lo_mm"] = float(slip_step[around_lo].sum())
    out["slip_rest_mm"] = float(slip_step[~after_td & ~around_lo].sum())
    out["touchdowns"] = int(np.sum(stance[1:] & ~stance[:-1])) if n > 1 else 0
    return out


STATUS = {0: "fast", 1: "solved", 2: "degraded", 3: "timeout", 4: "input_timeout",
          5: "no_input", 6: "rejected", 7: "solver_failed"}


def summarise(rec, dt: float, fell: bool, wall_s: float, node_stats: Optional[Dict] = None,
              mode: str = "lockstep") -> Dict[str, float]:
    stance = rec.stance
    slip_per_foot = (rec.slip_speed * stance).sum(axis=0) * dt * 1e3
    ok = rec.real_ok
    err = np.linalg.norm(rec.f_real - rec.f_cmd, axis=2)[ok]
    # a foot the gait's ramp has just set to normal_max 0 is commanded 0 N: the node reports
    # its utilisation as the cap (1000), which says nothing about friction; left out
    zeroed = np.nan_to_num(getattr(rec, "range_max", np.full(stance.shape, np.nan)), nan=1.0) <= 0.0
    util_cmd = rec.util_cmd[stance & ~zeroed]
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
    out.update(transition_metrics(rec, dt))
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


#: Columns of the load-transfer / torque-limit comparison (issue 14), with the targets.
TRANSITION_COLUMNS = [
    ("slip_mm", "slip mm", "{:.2f}"),
    ("slip_td_mm", "slip after touchdowns mm", "{:.2f}"),
    ("slip_lo_mm", "slip at lift-offs mm", "{:.2f}"),
    ("slip_rest_mm", "slip steady mm", "{:.2f}"),
    ("step_tr_N", "force step at transitions N", "{:.2f}"),
    ("step_max_N", "force step max N", "{:.2f}"),
    ("td_err_N", "touchdown err N", "{:.2f}"),
    ("lo_err_N", "lift-off err N", "{:.2f}"),
    ("tau_util", "torque util cmd", "{:.2f}"),
    ("sat_ms", "saturated ms", "{:.0f}"),
    ("fell", "falls", "{:d}"),
]


def transition_table(rows: Dict[str, Dict[str, float]]) -> str:
    """One row per (label: metrics), the issue-14 columns."""
    header = ["run"] + [c[1] for c in TRANSITION_COLUMNS]
    body = [[name] + [_fmt(f, r.get(k, math.nan)) for k, _, f in TRANSITION_COLUMNS] for name, r in rows.items()]
    return _table(header, body)
