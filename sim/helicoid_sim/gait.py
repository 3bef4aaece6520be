"""Gait scheduler (stand, tripod, ripple, wave) and swing-foot trajectories.

Each leg's phase is phi = (t / period + offset) mod 1; the leg swings while
phi < 1 - duty and is in stance otherwise. A swing ends early when the foot touches the
ground in its second half (``touchdown``); a foot still in the air when its swing time is
up keeps descending until it touches (so steps and blocks need no terrain map).

Swing trajectories are in the body frame. Horizontally a cubic Hermite from the lift-off
point to the touchdown point (nominal stance point + v * (stance time / 2 + the last quarter
of the swing)), both ends moving at the stance-foot velocity -v, done by 75 % of the
swing; after that the foot moves with the ground, so it lands at rest relative to it.
Vertically: up by ``step_height`` (30 % of the swing), hold, down to 3 mm above the nominal
ground by 80 % of the swing, then down at 0.06 m/s until it touches (at most
``reach_below`` under the nominal ground). Measured on the walking scenarios: landing
slowly and at rest is what keeps touchdown impacts (and the slip they cause in the other
feet) small.

Load transfer (``ramp_s`` > 0, :meth:`GaitScheduler.normal_range`): each stance foot gets a
per-tick normal-force range, sent to the node with the contact (payload v2,
``has_normal_range``). Over the last ``ramp_s`` before its scheduled lift-off the foot's
``normal_max`` falls linearly from the configured maximum to 0 and its ``normal_min`` from
the configured minimum to 0 (so the other feet take the load before the foot leaves);
over the first ``ramp_s`` after its touchdown ``normal_min`` is 0 and ``normal_max`` rises
linearly from 0 to the configured maximum. Outside both windows no range is sent (the
node's configured one applies). Linear, not smooth: a foot whose force is held by the cap
changes by at most ``normal_max * dt / ramp_s`` a step (150 N, 1 ms, 0.1 s: 1.5 N),
whatever its load, where a smoothstep's steepest part is 1.5x that; the cap meets a foot's
share (15 N of a 4.4 kg tripod) in the last / first tenth of the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np

from .model import LEGS

# name: (duty factor, phase offsets per leg in LEGS order lf lm lr rf rm rr)
GAITS: Dict[str, tuple] = {
    "stand": (1.0, (0, 0, 0, 0, 0, 0)),
    "tripod": (0.5, (0.0, 0.5, 0.0, 0.5, 0.0, 0.5)),
    # back-to-front waves on each side (lr, lm, lf), the right side half a cycle later:
    # at most two legs swing at a time
    "ripple": (2.0 / 3.0, (1 / 3, 2 / 3, 0.0, 5 / 6, 1 / 6, 1 / 2)),
    # one leg at a time: lr, lm, lf, rr, rm, rf
    "wave": (5.0 / 6.0, (4 / 6, 5 / 6, 0.0, 1 / 6, 2 / 6, 3 / 6)),
}
# swing shape, fractions of the swing time
H_END = 0.75  # horizontal motion to the touchdown point done
Z_UP_END, Z_DOWN_START, Z_DOWN_END = 0.3, 0.45, 0.8
APPROACH = 0.003  # m above the nominal ground at Z_DOWN_END ...
TOUCHDOWN_SPEED = 0.06  # m/s ... then down at this speed until contact

SWING_EDGE = 1e-9  # phase tolerance at the end of the swing window

DEFAULT_PERIOD = {"stand": 1.0, "tripod": 0.8, "ripple": 1.2, "wave": 2.4}


@dataclass
class LegPlan:
    """What the scheduler wants a leg to do this step."""

    stance: bool  # scheduled to carry load (it carries load only when it also touches)
    target: Optional[np.ndarray] = None  # swing: foot sphere centre, body frame
    target_vel: Optional[np.ndarray] = None
    landing: bool = False  # past H_END of the swing: the foot should move with the ground


def _hermite(p0, v0, p1, v1, s, T):
    """Cubic Hermite position and velocity at s in [0, 1] over duration T."""
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    p = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    v = (d00 * p0 + d10 * T * v0 + d01 * p1 + d11 * T * v1) / T
    return p, v


class GaitScheduler:
    """Phases, stance flags and swing targets for the six legs."""

    def __init__(self, gait: str = "stand", period: Optional[float] = None,
                 step_height: float = 0.04, reach_below: float = 0.03,
                 start_time: float = 0.0, nominal: Optional[Dict[str, np.ndarray]] = None,
                 ramp_s: float = 0.0):
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r}; one of {', '.join(GAITS)}")
        self.gait = gait
        self.duty, self.offsets = GAITS[gait]
        self.period = period or DEFAULT_PERIOD[gait]
        self.step_height = step_height
        self.reach_below = reach_below
        self.start_time = start_time
        self.nominal = nominal  # foot sphere centres of the nominal stance, body frame
        self.swing_time = (1.0 - self.duty) * self.period
        self.stance_time = self.duty * self.period
        self._swinging = {l: False for l in LEGS}
        self._landed = {l: False for l in LEGS}
        self._cycle = {l: -1 for l in LEGS}
        self._lift = {l: None for l in LEGS}
        self._lift_time = {l: 0.0 for l in LEGS}
        if not (ramp_s >= 0.0 and math.isfinite(ramp_s)):
            raise ValueError(f"ramp_s must be finite and >= 0, got {ramp_s}")
        self.ramp_s = float(ramp_s)
        self._touchdown_time = {l: -math.inf for l in LEGS}

    def phase(self, leg: str, t: float) -> float:
        k = LEGS.index(leg)
        return ((t - self.start_time) / self.period + self.offsets[k]) % 1.0

    def _cycle_index(self, leg: str, t: float) -> int:
        k = LEGS.index(leg)
        return int(math.floor((t - self.start_time) / self.period + self.offsets[k]))

    def plan(self, leg: str, t: float, foot_now: np.ndarray, touching: bool,
             v_body: np.ndarray) -> LegPlan:
        """Plan of ``leg`` at time t. ``foot_now``: its foot sphere centre (body frame);
        ``touching``: it touches the ground; ``v_body``: the body's reference velocity in
        the body frame (stance feet move at -v_body)."""
        if self.gait == "stand" or t < self.start_time:
            return LegPlan(True)
        ph = self.phase(leg, t)
        cyc = self._cycle_index(leg, t)
        in_swing_window = self._in_swing_window(ph)
        if in_swing_window and cyc != self._cycle[leg]:
            # a new swing starts
            self._cycle[leg] = cyc
            self._swinging[leg] = True
            self._landed[leg] = False
            self._lift[leg] = np.array(foot_now, dtype=float)
            self._lift_time[leg] = t - ph * self.period
        if not self._swinging[leg]:
            return LegPlan(True)
        tau = (t - self._lift_time[leg]) / self.swing_time
        if tau > 0.5 and touching:
            # touchdown: the swing is over, stance until the next swing window
            self._swinging[leg] = False
            self._landed[leg] = True
            self._touchdown_time[leg] = t
            return LegPlan(True)
        v = np.asarray(v_body, dtype=float)
        T = self.swing_time
        t_sw = tau * T
        nom = self.nominal[leg]
        lift = self._lift[leg]
        # horizontal: Hermite to the touchdown point over the first H_END of the swing, then
        # moving with the ground (-v in the body frame), so the foot lands at rest
        td = nom[:2] + v[:2] * (self.stance_time / 2.0 + (1.0 - H_END) * T)
        if tau < H_END:
            p, pv = _hermite(lift[:2], -v[:2], td[:2], -v[:2], tau / H_END, H_END * T)
        else:
            p, pv = td[:2] - v[:2] * (t_sw - H_END * T), -v[:2]
        # vertical: up by step_height, down to APPROACH above the nominal ground by
        # Z_DOWN_END of the swing, then down at TOUCHDOWN_SPEED until the foot touches
        zg = nom[2]
        z_top = max(lift[2], zg) + self.step_height
        if tau < Z_UP_END:
            u = tau / Z_UP_END
            z = lift[2] + (z_top - lift[2]) * (3 * u * u - 2 * u ** 3)
            zv = (z_top - lift[2]) * (6 * u - 6 * u * u) / (Z_UP_END * T)
        elif tau < Z_DOWN_START:
            z, zv = z_top, 0.0
        elif tau < Z_DOWN_END:
            u = (tau - Z_DOWN_START) / (Z_DOWN_END - Z_DOWN_START)
            z1 = zg + APPROACH
            # ends with the approach speed
            span = (Z_DOWN_END - Z_DOWN_START) * T
            z, zv = _hermite(np.array([z_top]), np.array([0.0]), np.array([z1]),
                             np.array([-TOUCHDOWN_SPEED]), u, span)
            z, zv = float(z[0]), float(zv[0])
        else:
            z = zg + APPROACH - TOUCHDOWN_SPEED * (t_sw - Z_DOWN_END * T)
            zv = -TOUCHDOWN_SPEED
            if z < zg - self.reach_below:
                z, zv = zg - self.reach_below, 0.0
        return LegPlan(False, np.array([p[0], p[1], z]), np.array([pv[0], pv[1], zv]), tau >= H_END)

    def _in_swing_window(self, ph: float) -> bool:
        """Phase ph inside the swing window; a leg whose phase sits exactly on the window's
        end (ripple's lf, wave's rf at the gait's start) is not (it would swing for no time)."""
        return ph < 1.0 - self.duty - SWING_EDGE

    def swinging(self, leg: str) -> bool:
        return self._swinging[leg]

    def next_lift_off(self, leg: str, t: float) -> float:
        """The time of ``leg``'s next scheduled lift-off at or after t (the start of its next
        swing window; inf for the stand gait)."""
        if self.gait == "stand":
            return math.inf
        k = LEGS.index(leg)
        if t <= self.start_time and self._in_swing_window(self.offsets[k] % 1.0):
            return self.start_time  # in its swing window when the gait starts: lifts at once
        x = (max(t, self.start_time) - self.start_time) / self.period + self.offsets[k]
        return self.start_time + (math.ceil(x - 1e-12) - self.offsets[k]) * self.period

    def ramp_factors(self, leg: str, t: float) -> Tuple[float, float]:
        """(unloading, loading) factors in [0, 1] at t, 1 outside the ramp windows: unloading
        (time to the next lift-off) / ramp_s, loading (time since the last touchdown) /
        ramp_s. Call after :meth:`plan` of the same step (touchdowns are seen there)."""
        if self.ramp_s <= 0.0 or self.gait == "stand":
            return 1.0, 1.0
        off = (self.next_lift_off(leg, t) - t) / self.ramp_s
        on = (t - self._touchdown_time[leg]) / self.ramp_s
        return min(max(off, 0.0), 1.0), min(max(on, 0.0), 1.0)

    def normal_range(self, leg: str, t: float, normal_min: float,
                     normal_max: float) -> Optional[Tuple[float, float]]:
        """The per-tick normal-force range (N) of stance foot ``leg`` at t, from the configured
        ``normal_min`` / ``normal_max``; None outside the ramp windows (or ramps off)."""
        off, on = self.ramp_factors(leg, t)
        if off >= 1.0 and on >= 1.0:
            return None
        hi = normal_max * min(off, on)
        lo = 0.0 if on < 1.0 else normal_min * off
        return min(lo, hi), hi
