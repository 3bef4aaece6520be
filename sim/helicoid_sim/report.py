"""Rebuilds the tables of a finished run from its results.json:
``python -m helicoid_sim.report out/sim/RUN/results.json`` (run from sim/)."""

import json
import sys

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


if __name__ == "__main__":
    print(tables(sys.argv[1]))
