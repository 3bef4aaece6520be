"""Pass criteria of a closed-loop run (used by ``--check``, the demo and the pytest).

Stated thresholds, for runs with the friction-cone stage (the equilibrating-only
baseline is expected to slip and is only checked for answering and not crashing):

* no fall;
* lockstep: no missed answer; real time: at most 2 % of the steps;
* foot slip: standing, total (all stance feet) at most 1 mm and the worst foot at most
  0.5 mm over the run; walking (touchdowns add some sliding), per simulated second: total
  at most 1 mm/s and the worst foot at most 0.3 mm/s;
* force tracking: MuJoCo's realised contact force within ``FERR_MEAN_N`` of the commanded
  one on average over stance-foot steps, and within ``FERR_P99_N`` at the 99th percentile
  (the maximum is reported, not checked: single touchdown and lift-off steps spike).
"""

from __future__ import annotations

from typing import Dict, List

SLIP_TOTAL_MM = {"stand": 1.0}  # over the run
SLIP_FOOT_MM = {"stand": 0.5}
SLIP_TOTAL_MM_PER_S = {"walk": 1.0}  # per simulated second
SLIP_FOOT_MM_PER_S = {"walk": 0.3}
FERR_MEAN_N = {"stand": 0.05, "walk": 0.25}
FERR_P99_N = {"stand": 0.5, "walk": 1.5}
REALTIME_MISS_FRACTION = 0.02


def kind(name: str) -> str:
    return "walk" if name.startswith("walk") else "stand"


def slip_limits(name: str, sim_s: float):
    """(total, worst foot) slip allowed for a run of ``sim_s`` simulated seconds, mm."""
    k = kind(name)
    if k == "walk":
        return SLIP_TOTAL_MM_PER_S[k] * sim_s, SLIP_FOOT_MM_PER_S[k] * sim_s
    return SLIP_TOTAL_MM[k], SLIP_FOOT_MM[k]


def failures(name: str, m: Dict[str, float], variant: str = "cones", mode: str = "lockstep") -> List[str]:
    out = []
    steps = max(1, int(round(m["sim_s"] * 1000)))
    if mode == "lockstep" and m["misses"] > 0:
        out.append(f"{m['misses']} answers missed the lockstep timeout")
    if mode == "realtime" and m["misses"] > REALTIME_MISS_FRACTION * steps:
        out.append(f"{m['misses']} of {steps} steps had a stale answer or overran")
    if variant != "cones":
        return out
    k = kind(name)
    if m["fell"]:
        out.append("the robot fell")
    total, foot = slip_limits(name, m["sim_s"])
    if m["slip_mm"] > total:
        out.append(f"total slip {m['slip_mm']:.2f} mm > {total:.2f} mm")
    if m["slip_foot_mm"] > foot:
        out.append(f"worst foot slip {m['slip_foot_mm']:.2f} mm > {foot:.2f} mm")
    if m["ferr_mean_N"] > FERR_MEAN_N[k]:
        out.append(f"mean force error {m['ferr_mean_N']:.3f} N > {FERR_MEAN_N[k]} N")
    if m["ferr_p99_N"] > FERR_P99_N[k]:
        out.append(f"99th-percentile force error {m['ferr_p99_N']:.2f} N > {FERR_P99_N[k]} N")
    return out
