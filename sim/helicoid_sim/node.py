"""The helicoid node for one simulator run, isolated, on the Python side's one launcher
(helicoid_ros.node.NodeProcess).

``start_node`` starts ``helicoid run --config CONFIG`` with its own iceoryx2 prefix, DDS
domain and loopback-only DDS, and (for the comparison baseline) the friction-cone stage off,
and waits until its ROS 2 output is up. ``run_stats`` reads the run's final statistics (ticks,
overruns, counters, latencies) from the JSON the node wrote at exit (``--summary``).
"""

from __future__ import annotations

from typing import Dict, Optional

from helicoid_ros.node import BINARY, CONFIG, NodeError, NodeProcess, unique_prefix

DEFAULT_BINARY = str(BINARY)
DEFAULT_CONFIG = str(CONFIG)

__all__ = ["DEFAULT_BINARY", "DEFAULT_CONFIG", "NodeError", "NodeProcess", "run_stats", "start_node",
           "unique_prefix"]


def start_node(binary: str = DEFAULT_BINARY, config: str = DEFAULT_CONFIG, domain_id: int = 0,
               prefix: Optional[str] = None, friction_cones: bool = True,
               extra: Optional[Dict[str, object]] = None, log_path: Optional[str] = None,
               workdir: Optional[str] = None) -> NodeProcess:
    """The node of one run, started and up (NodeError, with its log's tail, when it exits
    first or is not up in 20 s). Stop it with ``close()`` after ``run_stats``."""
    tag = "_cones" if friction_cones else "_eq"
    node = NodeProcess(config, binary=binary, workdir=workdir, tag=tag, prefix=prefix or unique_prefix("sim"),
                       sets={"allocator.friction_cones": bool(friction_cones), **(extra or {})},
                       domain_id=int(domain_id), log_path=log_path)
    return node.start(wait=True, timeout=20.0)


def run_stats(node: NodeProcess) -> Dict[str, float]:
    """The stopped node's final statistics from its summary; {} when it wrote none (it was
    killed)."""
    try:
        s = node.summary()
    except NodeError:
        return {}
    return {"ticks": s["ticks"], "overruns": s["overruns"],
            "rejected": s["rejected_samples"], "stale": s["stale_samples"],
            "wakeup_p99_us": round(s["wakeup_us"][1], 1), "compute_p99_us": round(s["compute_us"][1], 1),
            "compute_p50_us": round(s["compute_us"][0], 1), "exact_answers": s["exact_answers"],
            "solved_ticks": s["status"]["solved"]}
