"""Rebuilds the tables of a finished run from its results.json:
``python -m helicoid_sim.report out/sim/RUN/results.json`` (run from sim/).

``python -m helicoid_sim.report --transitions LABEL=out/sim/A/results.json LABEL2=...``
prints the load-transfer / torque-limit comparison (issue 14): one row per scenario, run
(label) and variant, with slip and its split, force steps, touchdown / lift-off errors,
commanded torque utilisation, saturation time and falls (``metrics.TRANSITION_COLUMNS``).
"""

import json
import sys
from typing import Dict, List

from . import metrics
from .runner import VARIANT_LABEL


def tables(path: str) -> str:
    with open(path) as f:
        r = json.load(f)
    parts = []
    for v, rs in r.items():
        parts.append(f"{VARIANT_LABEL.get(v, v)}:\n\n" + metrics.summary_table({n: x["metrics"] for n, x in rs.items()}))
    if "cones" in r and "eq" in r:
        parts.append("Side by side, friction cones vs equilibrating forces only:\n\n" + metrics.comparison_table(
            {n: x["metrics"] for n, x in r["cones"].items()}, {n: x["metrics"] for n, x in r["eq"].items()}))
    return "\n\n".join(parts) + "\n"


def transitions(labelled: List[str]) -> str:
    """``labelled``: "label=path/results.json" items; rows grouped by scenario."""
    runs: Dict[str, Dict[str, Dict]] = {}
    for item in labelled:
        label, _, path = item.partition("=")
        if not path:
            raise SystemExit(f"expected LABEL=PATH, got {item!r}")
        with open(path) as f:
            r = json.load(f)
        for v, rs in r.items():
            for name, x in rs.items():
                tag = label if v == "cones" else f"{label}, {v}"
                runs.setdefault(name, {})[f"{name}: {tag}"] = x["metrics"]
    rows: Dict[str, Dict] = {}
    for name in runs:
        rows.update(runs[name])
    return metrics.transition_table(rows) + "\n"


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--transitions":
        print(transitions(sys.argv[2:]))
    else:
        print(tables(sys.argv[1]))
