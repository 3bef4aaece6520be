"""Pass criteria of a closed-loop run (used by ``--check``, the demo and the pytest).

Stated thresholds, for runs with the friction-cone stage (the equilibrating-only
baseline is expected to slip and is only checked for answering and not crashing):

* no fall;
* lockstep: no missed answer; real time: at most 2 % of the steps;
* foot slip: total (all stance feet) at most ``SLIP_TOTAL_MM`` and the worst foot at most
  ``SLIP_FOOT_MM``, per scenario kind (standing / walking: touchdowns add some sliding);
* force tracking: MuJoCo's realised contact force within ``FERR_MEAN_N`` of the commanded
  one on average over stance-foot steps, and within ``FERR_P99_N`` at the 99th percentile
  (the maximum is reported, not checked: single touchdown and lift-off steps spike).
"""

from __future__ import annotations

from typing import Dict, List

SLIP_TOTAL_MM = {"stand": 1.0, "walk": 30.0}
SLIP_FOOT_MM = {"stand": 0.5, "walk": 10.0}
FERR_MEAN_N = {"stand": 0.05, "walk": 0.3}
FERR_P99_N = {"stand": 0.5, "walk": 3.0}
REALTIME_MISS_FRACTION = 0.02


def kind(name: str) -> str:
    return "walk" if name.startswith("walk") else "stand"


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
    if m["slip_mm"] > SLIP_TOTAL_MM[k]:
        out.append(f"total slip {m['slip_mm']:.2f} mm > {SLIP_TOTAL_MM[k]} mm")
    if m["slip_foot_mm"] > SLIP_FOOT_MM[k]:
        out.append(f"worst foot slip {m['slip_foot_mm']:.2f} mm > {SLIP_FOOT_MM[k]} mm")
    if m["ferr_mean_N"] > FERR_MEAN_N[k]:
        out.append(f"mean force error {m['ferr_mean_N']:.3f} N > {FERR_MEAN_N[k]} N")
    if m["ferr_p99_N"] > FERR_P99_N[k]:
        out.append(f"99th-percentile force error {m['ferr_p99_N']:.2f} N > {FERR_P99_N[k]} N")
    return out
