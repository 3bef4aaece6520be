"""Running scenarios against the node: one fresh, isolated node process per scenario and
variant ("cones": the shipped allocator; "eq": ``allocator.friction_cones: false``, the
equilibrating forces alone)."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Sequence

from . import metrics
from .node import DEFAULT_BINARY, DEFAULT_CONFIG, run_stats, start_node, unique_prefix
from .scenarios import Scenario
from .simulator import SimOptions, Simulator
from .transport import ClockOut, ContactStateOut, ForcesIn, make_clock_out, make_forces_in
from .model import LEGS

VARIANTS = {"cones": True, "eq": False}

#: The node's ``allocator.iteration_budget`` in lockstep runs unless told otherwise: a
#: budget in interior-point iterations, so that no clock decides an answer and a lockstep
#: run gives bit-identical forces run after run, however loaded the machine. 40 iterations
#: is about the shipped 500 us time budget on the development machine (10-14 us each).
LOCKSTEP_ITERATION_BUDGET = 40
VARIANT_LABEL = {"cones": "friction cones (shipped)", "eq": "equilibrating forces only"}


def config_normal_limits(config: str, overrides: Optional[Dict[str, object]] = None):
    """Per leg (in the config's payload order), the node's configured (normal_min,
    normal_max) in N: ``legs.defaults``, each ``legs.list`` entry's own values, then
    ``--set`` style ``overrides`` (``legs.defaults.normal_max``, ``legs.lr.normal_min``).
    The gait's load-transfer ramps run from and to these."""
    import yaml

    with open(config) as f:
        c = yaml.safe_load(f) or {}
    legs = c.get("legs", {}) or {}
    dflt = dict(legs.get("defaults", {}) or {})
    lst = [dict(x or {}) for x in (legs.get("list", []) or [])]
    ov = overrides or {}
    for key in ("normal_min", "normal_max"):
        if f"legs.defaults.{key}" in ov:
            dflt[key] = ov[f"legs.defaults.{key}"]
    lo, hi = [], []
    for k, leg in enumerate(lst):
        for key in ("normal_min", "normal_max"):
            if f"legs.{leg.get('name')}.{key}" in ov:
                leg[key] = ov[f"legs.{leg.get('name')}.{key}"]
        lo.append(float(leg.get("normal_min", dflt.get("normal_min", 0.0))))
        hi.append(float(leg.get("normal_max", dflt.get("normal_max", 1e8))))
    return lo, hi


@dataclass
class RunSettings:
    transport: str = "ros2"  # rclpy node (default), "dds" (Cyclone DDS) or "iceoryx2"
    ros2_waiter: str = "waitset"  # ros2: how the rclpy node waits ("waitset" or "executor")
    mode: str = "lockstep"  # or "realtime"
    domain_id: int = 0
    binary: str = DEFAULT_BINARY
    config: str = DEFAULT_CONFIG
    out_dir: Optional[str] = None
    plots: bool = True
    options: SimOptions = field(default_factory=SimOptions)
    node_extra: Dict[str, object] = field(default_factory=dict)
    # the node's allocator.iteration_budget; None: LOCKSTEP_ITERATION_BUDGET in lockstep,
    # 0 (the node's time budget) in real time
    iteration_budget: Optional[int] = None
    # the node's allocator.objective (min_interaction | max_margin); None: the config's
    objective: Optional[str] = None
    # the simulator publishes /clock and the node runs with use_sim_time (its input timeout,
    # hold and ramp on the simulated time, its stamps the simulator's): in both modes. In
    # lockstep simulated time stands still while the simulator computes, so a slow step of
    # a loaded machine never times the node's input out (before simulated time, lockstep runs
    # raised control.input_timeout_ms to 2000 ms for that).
    use_sim_time: bool = True

    def node_values(self) -> Dict[str, object]:
        """The node's ``--set`` overrides (besides the prefix, domain and cone stage): the
        iteration budget, ``ros.use_sim_time``, then ``node_extra``."""
        budget = self.iteration_budget
        if budget is None:
            budget = LOCKSTEP_ITERATION_BUDGET if self.mode == "lockstep" else 0
        values: Dict[str, object] = {"allocator.iteration_budget": int(budget)}
        if self.use_sim_time:
            values["ros.use_sim_time"] = True
        if self.objective is not None:
            values["allocator.objective"] = self.objective
        return {**values, **self.node_extra}
    log: Callable[[str], None] = lambda s: print(s, file=sys.stderr, flush=True)


@dataclass
class RunResult:
    scenario: str
    variant: str
    metrics: Dict[str, float]
    recorder: object
    node_stats: Dict[str, float]
    warmup_s: float
    plot: Optional[str] = None


class Session:
    """Shares one ``/foot_forces`` reader (the rclpy node "ros2" or the Cyclone DDS reader
    "dds": discovery once) and the sequence counter across the runs of a process; the
    iceoryx2 reader depends on each run's prefix and is made per run. ``forces_in``: a
    reader of the caller's to use instead (closed with the session)."""

    SHARED = ("ros2", "dds")

    def __init__(self, settings: RunSettings, forces_in: Optional[ForcesIn] = None):
        self.s = settings
        self.seq = 0
        self._shared: Optional[ForcesIn] = forces_in
        self._clock: Optional[ClockOut] = None
        if settings.out_dir:
            os.makedirs(settings.out_dir, exist_ok=True)

    @property
    def forces_in(self) -> Optional[ForcesIn]:
        """The shared reader (None before the first run, and for iceoryx2)."""
        return self._shared

    def _forces_in(self, prefix: str):
        if self._shared is not None or self.s.transport in self.SHARED:
            if self._shared is None:
                self._shared = make_forces_in(self.s.transport, LEGS, None, self.s.domain_id,
                                              ros2_waiter=self.s.ros2_waiter)
            return self._shared, False
        return make_forces_in(self.s.transport, LEGS, prefix, self.s.domain_id), True

    @property
    def clock(self) -> Optional[ClockOut]:
        """The /clock publisher (made with the first run when ``use_sim_time``)."""
        if self._clock is None and self.s.use_sim_time:
            self._clock = make_clock_out(self.s.transport, self.s.domain_id)
        return self._clock

    def run(self, sc: Scenario, variant: str = "cones", options: Optional[SimOptions] = None) -> RunResult:
        """One run; ``options``: the simulator's options for this run instead of the
        settings' (ramps, torque limits, ...)."""
        s = self.s
        prefix = unique_prefix(f"{sc.name}_{variant}")
        workdir = s.out_dir or None
        log_path = os.path.join(s.out_dir, f"node_{variant}_{sc.name}.log") if s.out_dir else None
        opts = options if options is not None else s.options
        opts.mode = s.mode
        lo, hi = config_normal_limits(s.config, s.node_values())
        if len(lo) != len(LEGS):
            raise RuntimeError(f"{s.config} lists {len(lo)} legs, the simulator has {len(LEGS)}")
        opts.normal_min, opts.normal_max = lo, hi
        node = start_node(s.binary, s.config, domain_id=s.domain_id, prefix=prefix,
                          friction_cones=VARIANTS[variant], extra=s.node_values(),
                          log_path=log_path, workdir=workdir)
        try:
            out = ContactStateOut(len(LEGS), prefix=prefix, version=opts.version())
            fin, own = self._forces_in(prefix)
            try:
                sim = Simulator(sc, out, fin, opts, seq_start=self.seq, clock=self.clock)
                warm = sim.warmup()
                rec = sim.run()
                self.seq = sim.seq
            finally:
                out.close()
                if own:
                    fin.close()
        finally:
            node.stop(5.0)
            stats = run_stats(node)
            node.close()
        m = metrics.summarise(rec, sim.m.opt.timestep, sim.fell, sim.wall_s, stats, s.mode)
        m["refreshes"] = int(getattr(sim, "refreshes", 0))
        res = RunResult(sc.name, variant, m, rec, stats, warm)
        m["payload_version"] = opts.version()
        m["ramp_s"] = float(opts.ramp_s)
        m["torque_limits"] = int(bool(opts.torque_limits))
        s.log(f"  {variant:5s} {sc.name:12s} {m['sim_s']:5.1f} s simulated in {m['wall_s']:5.1f} s"
              f" (warm-up {warm:.1f} s; payload v{opts.version()}, ramps {opts.ramp_s:g} s,"
              f" torque limits {'on' if opts.torque_limits else 'off'}): slip {m['slip_mm']:.2f} mm,"
              f" force step {m['step_max_N']:.2f} N, touchdown / lift-off error {m['td_err_N']:.2f} / {m['lo_err_N']:.2f} N,"
              f" saturated {m['sat_ms']:.0f} ms, max util {m['util_cmd']:.2f},"
              f" F err mean {m['ferr_mean_N']:.3f} N, misses {m['misses']} (late answers re-asked {m['refreshes']}: normal, see the notes),"
              f" falls {m['fell']}, mean answer lag {m['lag_mean']:.2f} steps")
        if s.plots and s.out_dir:
            from .plots import run_plot

            res.plot = run_plot(rec, sim.m.opt.timestep,
                                f"{sc.name} ({VARIANT_LABEL[variant]}): {sc.description}",
                                os.path.join(s.out_dir, f"{variant}_{sc.name}.png"))
        return res

    def close(self) -> None:
        if self._shared is not None:
            self._shared.close()
            self._shared = None
        if self._clock is not None:
            self._clock.close()
            self._clock = None


TRANSPORT_LABEL = {
    "ros2": "ROS 2 /foot_forces, rclpy node (Fast DDS, default QoS)",
    "dds": "ROS 2 /foot_forces, Cyclone DDS reader",
    "iceoryx2": "the iceoryx2 mirror helicoid/foot_forces",
}


def transport_label(settings: RunSettings) -> str:
    label = TRANSPORT_LABEL.get(settings.transport, settings.transport)
    if settings.transport == "ros2" and settings.ros2_waiter != "waitset":
        label += f", {settings.ros2_waiter} waiter"
    return label


def run_suite(scenarios: Sequence[Scenario], variants: Sequence[str], settings: RunSettings):
    """Runs every scenario for every variant; returns {variant: {scenario: RunResult}}."""
    session = Session(settings)
    results: Dict[str, Dict[str, RunResult]] = {v: {} for v in variants}
    try:
        for v in variants:
            settings.log(f"== {VARIANT_LABEL[v]} ({settings.mode}, forces over {transport_label(settings)}) ==")
            for sc in scenarios:
                results[v][sc.name] = session.run(sc, v)
    finally:
        session.close()
    return results


def write_outputs(results, settings: RunSettings, scenarios: Sequence[Scenario]) -> str:
    """Tables (printed and in summary.md), results.json, comparison plot."""
    parts = []
    desc = "\n".join(f"- `{sc.name}`: {sc.description}" for sc in scenarios)
    for v, rs in results.items():
        parts.append(f"### {VARIANT_LABEL[v]} ({settings.mode}, forces over {transport_label(settings)})\n\n"
                     + metrics.summary_table({n: r.metrics for n, r in rs.items()}))
    if "cones" in results and "eq" in results:
        parts.append("### side by side: friction cones vs equilibrating forces only\n\n" +
                     metrics.comparison_table({n: r.metrics for n, r in results["cones"].items()},
                                              {n: r.metrics for n, r in results["eq"].items()}))
    text = "\n\n".join(parts) + "\n\nScenarios:\n" + desc + "\n"
    if settings.mode == "lockstep":
        text += "\n" + metrics.TIMING_NOTES
    if settings.out_dir:
        with open(os.path.join(settings.out_dir, "summary.md"), "w") as f:
            f.write(text)
        with open(os.path.join(settings.out_dir, "results.json"), "w") as f:
            json.dump({v: {n: {"metrics": r.metrics, "node": r.node_stats, "warmup_s": r.warmup_s}
                           for n, r in rs.items()} for v, rs in results.items()}, f, indent=1)
        if settings.plots and "cones" in results and "eq" in results:
            from .plots import comparison_plot

            comparison_plot({n: r.recorder for n, r in results["cones"].items()},
                            {n: r.recorder for n, r in results["eq"].items()}, 0.001,
                            os.path.join(settings.out_dir, "comparison_slip.png"))
    return text
