"""The closed-loop scenarios."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from . import model as M
from .simulator import Push

PUSH_FRACTION = 0.3  # lateral push, fraction of the robot's weight


@dataclass
class Scenario:
    name: str
    description: str
    terrain: M.Terrain
    duration: float  # s
    gait: str = "stand"
    speed: Tuple[float, float] = (0.0, 0.0)  # m/s, body frame (x forward)
    gait_start: float = 0.5  # s of standing before the gait starts
    period: Optional[float] = None  # gait cycle, s (default per gait)
    step_height: float = 0.04  # m
    push: Optional[Push] = None
    yaw_deg: float = 0.0
    start_xy: Tuple[float, float] = (0.0, 0.0)
    payload_kg: float = 0.0  # a load fixed in the body, kg
    stance_scale: float = 1.0  # nominal feet at this multiple of model.NOMINAL_FEET (wide stance > 1)


def _push() -> Push:
    return Push((0.0, PUSH_FRACTION * M.TOTAL_MASS * 9.81, 0.0), start=1.0, duration=3.0, ramp=0.3)


#: the heavy scenarios' load: with it and the 1.2x wide stance the equilibrating forces
#: (about 40 N a foot, vertical) need 5.4 N m at the hip pitch motors (0.136 N m per N of
#: normal force), beyond their 5 N m; an inward ground force on each foot (the feet pushing
#: outwards) takes 0.119 N m per N off the pitch motor and adds 0.122 N m per N at the knee:
#: at 0.5 of the normal force (inside the usable mu 0.8 x 0.9 cone) every joint needs at
#: most ~3.1 N m, so a torque-feasible allocation exists
HEAVY_PAYLOAD_KG = 20.0
WIDE_STANCE = 1.2


def all_scenarios() -> Dict[str, Scenario]:
    s = [
        Scenario("stand_flat", "stand on flat ground (mu 0.8)", M.flat(), 5.0),
        Scenario("push", f"stand on flat ground (mu 0.8), lateral push {PUSH_FRACTION:g} m g for 3 s",
                 M.flat(), 5.0, push=_push()),
        Scenario("slope", "stand on a 20 deg slope (mu 0.45), body parallel to it", M.slope(20.0, 0.45), 5.0),
        Scenario("patch", f"stand, middle feet lm/rm on mu 0.2 patches (rest mu 0.8), lateral push {PUSH_FRACTION:g} m g",
                 M.patches_under(("lm", "rm"), 0.2), 5.0, push=_push()),
        Scenario("walk_flat", "tripod walk on flat ground (mu 0.8), 0.1 m/s, 20 s",
                 M.flat(), 20.0, gait="tripod", speed=(0.1, 0.0)),
        Scenario("walk_slope", "ripple walk across a 20 deg slope (mu 0.45), 0.05 m/s",
                 M.slope(20.0, 0.45), 10.0, gait="ripple", speed=(0.05, 0.0)),
        Scenario("walk_blocks", "wave walk over uneven blocks up to 2 cm (mu 0.8), 0.05 m/s",
                 M.blocks(), 12.0, gait="wave", speed=(0.05, 0.0), step_height=0.05,
                 start_xy=(0.15, 0.0)),
        Scenario("heavy_wide", f"stand with a {HEAVY_PAYLOAD_KG:g} kg payload, feet {WIDE_STANCE:g}x wide (mu 0.8): "
                 "the equilibrating forces need more than the 5 N m motors have",
                 M.flat(), 5.0, payload_kg=HEAVY_PAYLOAD_KG, stance_scale=WIDE_STANCE),
        Scenario("walk_push", f"tripod walk on flat ground (mu 0.8), 0.1 m/s, lateral push {PUSH_FRACTION:g} m g "
                 "from 2 s for 3 s", M.flat(), 8.0, gait="tripod", speed=(0.1, 0.0),
                 push=Push((0.0, PUSH_FRACTION * M.TOTAL_MASS * 9.81, 0.0), start=2.0, duration=3.0, ramp=0.3)),
    ]
    return {x.name: x for x in s}


#: the issue's six scenarios, in order (walk_blocks is extra)
DEFAULT_SET = ("stand_flat", "push", "slope", "patch", "walk_flat", "walk_slope")


def shortened(sc: Scenario, duration: float) -> Scenario:
    from dataclasses import replace

    return replace(sc, duration=duration)
