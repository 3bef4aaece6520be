"""Command line of the reference simulator.

    python sim/run.py --scenario walk_flat                # one scenario, lockstep, ROS 2 (rclpy)
    python sim/run.py --all --compare --out out/sim       # every scenario, cones vs eq-only
    python sim/run.py --list

Each scenario runs against its own freshly started node (``target/release/helicoid``,
config/hexapod.yaml with a unique iceoryx2 prefix, the DDS domain of --domain-id /
ROS_DOMAIN_ID, loopback-only DDS); the answers come from /foot_forces through an rclpy
node (--transport ros2, the default: run with the venv's python), Cyclone DDS (dds) or
iceoryx2. Prints the summary table(s); writes summary.md, results.json, node logs and PNG
plots to --out. Exit status: 0, or 1 when --check finds a failed criterion (a fall,
missed answers, slip or force error over the thresholds of ``checks``), 2 on bad arguments
or when the node could not be run. Lockstep runs give the node a budget in interior-point
iterations (--iteration-budget, default 40) instead of time: they repeat bit for bit.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from . import checks
from .node import DEFAULT_BINARY, DEFAULT_CONFIG, NodeError
from .runner import LOCKSTEP_ITERATION_BUDGET, RunSettings, run_suite, write_outputs
from .scenarios import DEFAULT_SET, all_scenarios, shortened
from .simulator import DEFAULT_NORMAL_DAMPING, SimOptions
from .transport import TRANSPORTS


def main(argv=None) -> int:
    scs = all_scenarios()
    p = argparse.ArgumentParser(prog="python sim/run.py", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", "-s", action="append", choices=sorted(scs),
                   help="scenario to run (repeatable)")
    p.add_argument("--all", action="store_true",
                   help=f"the issue's scenarios: {', '.join(DEFAULT_SET)}")
    p.add_argument("--extra", action="store_true", help="with --all: also walk_blocks")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--compare", action="store_true",
                   help="also run each scenario with the equilibrating forces alone "
                        "(allocator.friction_cones: false) and print both side by side")
    p.add_argument("--eq-only", action="store_true", help="run only the equilibrating-forces baseline")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--realtime-factor", type=float, default=1.0, metavar="F",
                   help="real time: simulated seconds per wall second (below 1 on a slow "
                        "machine; default 1)")
    p.add_argument("--transport", choices=TRANSPORTS, default="ros2",
                   help="where the forces come from: ros2 (default): ROS 2 /foot_forces read "
                        "by an rclpy node (Fast DDS, default QoS); dds: the same topic over "
                        "Cyclone DDS (no ROS); iceoryx2: the node's iceoryx2 mirror")
    p.add_argument("--ros2-waiter", choices=("waitset", "executor"), default="waitset",
                   help="--transport ros2: how the rclpy node waits for /foot_forces: its own "
                        "rcl wait set, every queued message taken per wake-up (default), or "
                        "a SingleThreadedExecutor's spin_once (one callback per call, slower)")
    p.add_argument("--duration", type=float, default=None, help="override every scenario's duration, s")
    p.add_argument("--out", default=None, help="output folder (summary, plots, logs)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--domain-id", type=int, default=None,
                   help="DDS domain (default: ROS_DOMAIN_ID, else 0)")
    p.add_argument("--node", default=DEFAULT_BINARY, help="the helicoid binary")
    p.add_argument("--config", default=DEFAULT_CONFIG, help="node configuration to start from")
    p.add_argument("--no-mu-override", action="store_true",
                   help="do not send the terrain's true mu; the node uses its configured mu")
    p.add_argument("--contact-damping", type=float, default=1000.0, metavar="B",
                   help="MuJoCo contact damping b in 1/s (solref -k -b, k MuJoCo's default "
                        "stiffness); default 1000 = 1/timestep; 0: MuJoCo's default solref "
                        "0.02 1 (b = 105/s, rolling stance feet creep)")
    p.add_argument("--normal-damping", type=float, default=DEFAULT_NORMAL_DAMPING, metavar="B",
                   help="the feet's contact damping on the normal row in 1/s (the friction rows keep "
                        "--contact-damping); default %(default)g: a landing foot's impact spreads "
                        "over a few steps; 0: the same as --contact-damping (the stiff landing: "
                        "13 N touchdown impacts)")
    p.add_argument("--no-land-at-rest", action="store_true",
                   help="landing feet follow the gait's body-frame target (which assumes the "
                        "reference twist) instead of a world-fixed point with the body's actual "
                        "twist fed forward (they then touch down moving at ~20-30 mm/s)")
    p.add_argument("--iteration-budget", type=int, default=None, metavar="N",
                   help="the node's allocator.iteration_budget: interior-point iterations per "
                        "allocation, 1-500, so that no clock decides an answer (repeatable runs); "
                        "0: the node's time budget. Default: "
                        f"{LOCKSTEP_ITERATION_BUDGET} in lockstep, 0 in real time")
    p.add_argument("--ramp-s", type=float, default=0.0, metavar="S",
                   help="load transfer: each foot's normal-force range ramps to 0 over the last S "
                        "seconds before lift-off and from 0 over the first S after touchdown "
                        "(payload v2); default 0: off. 0.2 keeps every foot's step under 1.5 N in "
                        "the tripod (0.1: 2.7 N, the other feet follow a ramped one amplified)")
    p.add_argument("--torque-limits", choices=("on", "off"), default="off",
                   help="on: send each stance leg's Jacobian and its motors' torque limits "
                        "(payload v2), so the allocation keeps the motors below saturation")
    p.add_argument("--objective", default=None, metavar="MODE",
                   help="the node's allocator.objective (min_interaction or max_margin); "
                        "default: the config's")
    p.add_argument("--payload-version", type=int, choices=(0, 1, 2), default=0,
                   help="0 (default): 2 when ramps or torque limits are on, else 1")
    p.add_argument("--clock", choices=("sim", "system"), default="sim",
                   help="sim (default): publish /clock and run the node with use_sim_time (its "
                        "timeouts and stamps in simulated time); system: no /clock, the node on "
                        "its system clocks")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when a run with the friction-cone stage fails a criterion")
    a = p.parse_args(argv)

    if a.list:
        for sc in scs.values():
            print(f"{sc.name:12s} {sc.duration:5.1f} s  {sc.description}  [{sc.terrain.describe()}]")
        return 0
    names = list(a.scenario or [])
    if a.all:
        names = list(DEFAULT_SET) + (["walk_blocks"] if a.extra else []) + [n for n in names if n not in DEFAULT_SET]
    if not names:
        p.error("give --scenario NAME (repeatable), --all or --list")
    chosen = [scs[n] for n in dict.fromkeys(names)]
    if a.iteration_budget is not None and not 0 <= a.iteration_budget <= 500:
        p.error("--iteration-budget in 0..500")
    if not (a.ramp_s >= 0 and a.ramp_s < 10):
        p.error("--ramp-s in [0, 10)")
    if a.payload_version == 1 and (a.ramp_s > 0 or a.torque_limits == "on"):
        p.error("--ramp-s and --torque-limits on need payload version 2")
    if not a.realtime_factor > 0:
        p.error("--realtime-factor must be > 0")
    if a.duration is not None:
        if not a.duration > 0:
            p.error("--duration must be > 0")
        chosen = [shortened(sc, a.duration) for sc in chosen]
    domain = a.domain_id if a.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    if not 0 <= domain <= 232:
        p.error("--domain-id in 0..232")
    variants = ["eq"] if a.eq_only else (["cones", "eq"] if a.compare else ["cones"])
    out = a.out
    if out is None and not a.no_plots:
        out = os.path.join("out", "sim", time.strftime("%Y%m%d-%H%M%S"))
    settings = RunSettings(transport=a.transport, ros2_waiter=a.ros2_waiter, mode=a.mode,
                           domain_id=domain, binary=a.node, config=a.config, out_dir=out,
                           plots=not a.no_plots, iteration_budget=a.iteration_budget,
                           objective=a.objective, use_sim_time=a.clock == "sim",
                           options=SimOptions(mu_override=not a.no_mu_override,
                                              ramp_s=a.ramp_s, torque_limits=a.torque_limits == "on",
                                              normal_damping=(a.normal_damping if a.normal_damping > 0 and a.contact_damping > 0 else None),
                                              land_at_rest=not a.no_land_at_rest,
                                              payload_version=a.payload_version,
                                              contact_damping=a.contact_damping if a.contact_damping > 0 else None,
                                              realtime_factor=a.realtime_factor))
    t0 = time.monotonic()
    try:
        results = run_suite(chosen, variants, settings)
    except NodeError as e:
        print(f"sim: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"sim: {e}", file=sys.stderr)
        return 2
    text = write_outputs(results, settings, chosen)
    print()
    print(text)
    if out:
        print(f"outputs in {out}/ (summary.md, results.json, *.png, node logs); "
              f"{time.monotonic() - t0:.0f} s wall")
    rc = 0
    if a.check:
        for v, rs in results.items():
            for name, r in rs.items():
                failures = checks.failures(name, r.metrics, variant=v, mode=a.mode)
                for f in failures:
                    print(f"CHECK FAILED: {v} {name}: {f}")
                    rc = 1
        if rc == 0:
            print("checks passed")
    return rc


if __name__ == "__main__":
    sys.exit(main())
