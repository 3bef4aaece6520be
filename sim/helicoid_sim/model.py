"""The reference hexapod as MJCF, its terrains, and its leg kinematics.

Robot (``ROBOT``; every figure is also in sim/README.md):

* body: a 0.30 x 0.16 x 0.05 m box of 2.70 kg (inertia of a uniform box:
  Ixx 6.32e-3, Iyy 2.08e-2, Izz 2.60e-2 kg m^2);
* six legs lf, lm, lr, rf, rm, rr (the payload order of config/hexapod.yaml), hips at
  (+-0.13, +-0.07, 0) and (0, +-0.08, 0) m, mounted at yaw 45, 90, 135 deg (left) and
  -45, -90, -135 deg (right);
* each leg: hip yaw (coxa 0.045 m, 0.06 kg), hip pitch (femur 0.09 m, 0.12 kg), knee (tibia
  0.12 m, 0.08 kg) and a sphere foot (radius 12 mm, 0.02 kg): 0.28 kg a leg, uniform
  capsule inertias; joints with armature 5e-4 kg m^2 (a small geared servo's reflected rotor)
  and damping 0.01 N m s/rad;
* torque actuators, +-5 N m per joint;
* collision: the tibia's capsule ends one foot radius before the foot centre (the sphere
  covers the end), so a heavily loaded foot sunk a few mm into the soft contact does not
  let its tibia touch the ground (4 mm of clearance otherwise: a tripod under a push sank
  that far);
* total 4.38 kg. Standing height 0.12 m (body origin above the ground), feet at
  (+-0.22, +-0.16), (0, +-0.20) in the body frame.

Contact physics follows shared NOTES (measured): elliptic friction cones, impratio 10,
10 noslip iterations, 1 ms step, so that foot slip measures the allocation and not MuJoCo's
soft contacts. Terrain geoms carry the friction coefficient (``priority="1"``: the
terrain's friction is the contact's, whatever the foot geom says).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

LEGS = ("lf", "lm", "lr", "rf", "rm", "rr")

# Geometry (m), masses (kg).
BODY_HALF = (0.15, 0.08, 0.025)
BODY_MASS = 2.70
HIPS = {
    "lf": (0.13, 0.07, 0.0), "lm": (0.0, 0.08, 0.0), "lr": (-0.13, 0.07, 0.0),
    "rf": (0.13, -0.07, 0.0), "rm": (0.0, -0.08, 0.0), "rr": (-0.13, -0.07, 0.0),
}
MOUNT_YAW_DEG = {"lf": 45.0, "lm": 90.0, "lr": 135.0, "rf": -45.0, "rm": -90.0, "rr": -135.0}
L_COXA, L_FEMUR, L_TIBIA = 0.045, 0.09, 0.12
M_COXA, M_FEMUR, M_TIBIA, M_FOOT = 0.06, 0.12, 0.08, 0.02
FOOT_RADIUS = 0.012
LINK_RADIUS = 0.010
TORQUE_LIMIT = 5.0  # N m
ARMATURE = 5e-4
DAMPING = 0.01
STAND_HEIGHT = 0.12  # body origin above the ground, m
NOMINAL_FEET = {  # contact points in the body frame at standing height (z = -STAND_HEIGHT)
    "lf": (0.22, 0.16), "lm": (0.0, 0.20), "lr": (-0.22, 0.16),
    "rf": (0.22, -0.16), "rm": (0.0, -0.20), "rr": (-0.22, -0.16),
}
TOTAL_MASS = BODY_MASS + 6 * (M_COXA + M_FEMUR + M_TIBIA + M_FOOT)

DEFAULT_MU = 0.8

# contype/conaffinity: robot geoms collide with terrain, never with each other.
_ROBOT_COL = 'contype="2" conaffinity="1"'
_TERRAIN_COL = 'contype="1" conaffinity="2"'


@dataclass
class Box:
    """A terrain box: centre (world, m), half sizes (m), friction, optional euler (deg)."""

    pos: Tuple[float, float, float]
    size: Tuple[float, float, float]
    mu: float = DEFAULT_MU
    euler: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: str = "0.55 0.55 0.5 1"
    name: str = ""


@dataclass
class Terrain:
    """A ground plane (optionally tilted about world x by ``slope_deg``: the ground rises
    towards +y) and boxes on it."""

    name: str = "flat"
    mu: float = DEFAULT_MU
    slope_deg: float = 0.0
    boxes: List[Box] = field(default_factory=list)

    @property
    def normal(self) -> np.ndarray:
        a = math.radians(self.slope_deg)
        return np.array([0.0, -math.sin(a), math.cos(a)])

    def describe(self) -> str:
        parts = [f"plane mu {self.mu:g}"]
        if self.slope_deg:
            parts.append(f"slope {self.slope_deg:g} deg")
        lows = sorted({b.mu for b in self.boxes if b.mu < self.mu})
        if lows:
            parts.append("patches mu " + "/".join(f"{m:g}" for m in lows))
        if any(b.size[2] > 0.002 for b in self.boxes):
            parts.append(f"{sum(1 for b in self.boxes if b.size[2] > 0.002)} blocks")
        return ", ".join(parts)


def flat(mu: float = DEFAULT_MU) -> Terrain:
    return Terrain("flat", mu)


def slope(deg: float = 20.0, mu: float = 0.45) -> Terrain:
    return Terrain(f"slope{deg:g}", mu, slope_deg=deg)


def patches_under(legs: Sequence[str], mu_patch: float = 0.2, mu: float = DEFAULT_MU,
                  half: float = 0.05) -> Terrain:
    """Flat ground with a 1 mm thin square patch of ``mu_patch`` under each named foot of a
    robot standing at the origin."""
    boxes = [
        Box((NOMINAL_FEET[l][0], NOMINAL_FEET[l][1], 0.0005), (half, half, 0.0005), mu_patch,
            rgba="0.6 0.8 1 1", name=f"patch_{l}")
        for l in legs
    ]
    return Terrain("patch", mu, boxes=boxes)


def strip(x0: float, x1: float, mu_strip: float = 0.2, mu: float = DEFAULT_MU,
          half_width: float = 0.6) -> Terrain:
    """Flat ground crossed by a 1 mm thin low-friction strip between x0 and x1."""
    b = Box(((x0 + x1) / 2, 0.0, 0.0005), ((x1 - x0) / 2, half_width, 0.0005), mu_strip,
            rgba="0.6 0.8 1 1", name="strip")
    return Terrain("strip", mu, boxes=[b])


def blocks(x0: float = 0.35, x1: float = 1.55, max_height: float = 0.02, cell: float = 0.1,
           half_width: float = 0.4, seed: int = 3, mu: float = DEFAULT_MU) -> Terrain:
    """Flat ground, then a field of uneven blocks (heights uniform in [0, max_height],
    seeded) between x0 and x1."""
    rng = np.random.default_rng(seed)
    boxes = []
    nx, ny = int(round((x1 - x0) / cell)), int(round(2 * half_width / cell))
    for i in range(nx):
        for j in range(ny):
            h = float(rng.uniform(0.0, max_height))
            if h < 0.002:
                continue
            cx, cy = x0 + (i + 0.5) * cell, -half_width + (j + 0.5) * cell
            shade = 0.45 + 8 * h
            boxes.append(Box((cx, cy, h / 2), (cell / 2, cell / 2, h / 2), mu,
                             rgba=f"{shade:.2f} {shade:.2f} 0.4 1", name=f"block_{i}_{j}"))
    return Terrain("blocks", mu, boxes=boxes)


def _capsule_inertial(mass: float, length: float, axis: str = "x") -> str:
    # uniform rod along the axis, centred at half length
    r = LINK_RADIUS
    i_ax = 0.5 * mass * r * r
    i_perp = mass * (3 * r * r + length * length) / 12.0
    diag = {"x": (i_ax, i_perp, i_perp), "z": (i_perp, i_perp, i_ax)}[axis]
    pos = {"x": f"{length / 2} 0 0", "z": f"0 0 {-length / 2}"}[axis]
    return f'<inertial pos="{pos}" mass="{mass}" diaginertia="{diag[0]:.4e} {diag[1]:.4e} {diag[2]:.4e}"/>'


def _leg_xml(name: str, foot_col: str = _ROBOT_COL) -> str:
    hx, hy, hz = HIPS[name]
    yaw = MOUNT_YAW_DEG[name]
    j = f'armature="{ARMATURE}" damping="{DAMPING}" limited="true"'
    foot_i = 0.4 * M_FOOT * FOOT_RADIUS ** 2
    return f"""
    <body name="{name}_coxa" pos="{hx} {hy} {hz}" euler="0 0 {yaw}">
      <joint name="{name}_yaw" type="hinge" axis="0 0 1" range="-70 70" {j}/>
      {_capsule_inertial(M_COXA, L_COXA)}
      <geom type="capsule" fromto="0 0 0 {L_COXA} 0 0" size="{LINK_RADIUS}" {_ROBOT_COL} group="1" rgba="0.3 0.3 0.35 1"/>
      <body name="{name}_femur" pos="{L_COXA} 0 0">
        <joint name="{name}_pitch" type="hinge" axis="0 1 0" range="-100 100" {j}/>
        {_capsule_inertial(M_FEMUR, L_FEMUR)}
        <geom type="capsule" fromto="0 0 0 {L_FEMUR} 0 0" size="{LINK_RADIUS}" {_ROBOT_COL} group="1" rgba="0.2 0.4 0.7 1"/>
        <body name="{name}_tibia" pos="{L_FEMUR} 0 0">
          <joint name="{name}_knee" type="hinge" axis="0 1 0" range="-10 170" {j}/>
          {_capsule_inertial(M_TIBIA, L_TIBIA)}
          <geom type="capsule" fromto="0 0 0 {L_TIBIA - FOOT_RADIUS} 0 0" size="{LINK_RADIUS * 0.8}" {_ROBOT_COL} group="1" rgba="0.8 0.5 0.2 1"/>
          <body name="{name}_foot" pos="{L_TIBIA} 0 0">
            <inertial pos="0 0 0" mass="{M_FOOT}" diaginertia="{foot_i:.3e} {foot_i:.3e} {foot_i:.3e}"/>
            <geom name="{name}_foot" type="sphere" size="{FOOT_RADIUS}" friction="1.0 0.005 0.0001" condim="3" {foot_col} group="1" rgba="0.1 0.1 0.1 1"/>
          </body>
        </body>
      </body>
    </body>"""


#: MuJoCo's default contact stiffness for solref (0.02, 1) and solimp dmax 0.95, N/m per
#: unit effective mass: k = 1 / (dmax^2 timeconst^2 dampratio^2)
DEFAULT_CONTACT_STIFFNESS = 1.0 / (0.95 ** 2 * 0.02 ** 2)


def mjcf(terrain: Terrain, impratio: float = 10.0, noslip_iterations: int = 10,
         timestep: float = 0.001, cone: str = "elliptic",
         contact_damping: Optional[float] = None, payload_kg: float = 0.0,
         normal_damping: Optional[float] = None) -> str:
    """The MJCF text of the robot on ``terrain``.

    ``payload_kg``: a load fixed in the body (kg, >= 0), added to the body box's mass and
    inertia (the heavy scenarios: more than the motors can hold with the equilibrating
    forces).

    ``contact_damping``: None keeps MuJoCo's default contact reference (solref 0.02 1);
    a number b (1/s) gives solref = (-k, -b) with k MuJoCo's default stiffness. The friction
    rows of a contact share it: MuJoCo drives a contact's tangential velocity to zero only
    at the rate b (the default b = 2 / (dmax timeconst) = 105 /s), which lets a rolling stance
    foot creep by a fraction of a mm/s while walking; noslip iterations do not remove that.
    b = 1 / timestep removes most of it (measured: 8x less walking slip).

    ``normal_damping``: None: the normal row shares ``contact_damping``. A number b_n (1/s):
    the feet's contacts with the terrain become explicit pairs whose normal row has
    solref (-k, -b_n) and whose friction rows keep (-k, -contact_damping)
    (``solreffriction``): b = 1000 /s on the normal row stops a landing foot within one step
    (a 0.06 m/s touchdown: a 13 N impact nobody commanded), a softer normal row spreads it
    while the friction rows still stop the rolling creep."""
    bx, by, bz = BODY_HALF
    if not payload_kg >= 0.0:
        raise ValueError(f"payload_kg must be >= 0, got {payload_kg}")
    body_mass = BODY_MASS + float(payload_kg)
    ixx = body_mass * ((2 * by) ** 2 + (2 * bz) ** 2) / 12
    iyy = body_mass * ((2 * bx) ** 2 + (2 * bz) ** 2) / 12
    izz = body_mass * ((2 * bx) ** 2 + (2 * by) ** 2) / 12
    sol = "" if contact_damping is None else f' solref="{-DEFAULT_CONTACT_STIFFNESS:.1f} {-float(contact_damping):.1f}"'
    pairs = ""
    if normal_damping is not None:
        if contact_damping is None:
            raise ValueError("normal_damping needs contact_damping (the friction rows' damping)")
        foot_col = 'contype="0" conaffinity="0"'  # the feet touch the terrain through the pairs only
        ground = [("ground", terrain.mu)] + [(b.name or f"box{k}", b.mu) for k, b in enumerate(terrain.boxes)]
        pairs = "\n".join(
            f'    <pair geom1="{n}_foot" geom2="{g}" condim="3" friction="{mu} {mu} 0.005 0.0001 0.0001" '
            f'solref="{-DEFAULT_CONTACT_STIFFNESS:.1f} {-float(normal_damping):.1f}" '
            f'solreffriction="{-DEFAULT_CONTACT_STIFFNESS:.1f} {-float(contact_damping):.1f}"/>'
            for n in LEGS for g, mu in ground)
        pairs = f"  <contact>\n{pairs}\n  </contact>\n"
    else:
        foot_col = _ROBOT_COL
    legs = "".join(_leg_xml(n, foot_col) for n in LEGS)
    acts = "\n".join(
        f'    <motor name="{n}_{jn}" joint="{n}_{jn}" gear="1" ctrllimited="true" ctrlrange="{-TORQUE_LIMIT} {TORQUE_LIMIT}"/>'
        for n in LEGS for jn in ("yaw", "pitch", "knee")
    )
    boxes = "\n".join(
        f'    <geom name="{b.name or f"box{k}"}" type="box" pos="{b.pos[0]} {b.pos[1]} {b.pos[2]}" '
        f'size="{b.size[0]} {b.size[1]} {b.size[2]}" euler="{b.euler[0]} {b.euler[1]} {b.euler[2]}" '
        f'friction="{b.mu} 0.005 0.0001" priority="1"{sol} {_TERRAIN_COL} group="0" rgba="{b.rgba}"/>'
        for k, b in enumerate(terrain.boxes)
    )
    return f"""<mujoco model="helicoid_hexapod">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="{cone}" impratio="{impratio}"
          noslip_iterations="{noslip_iterations}" gravity="0 0 -9.81"/>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.4 0.45" rgb2="0.3 0.35 0.4" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 0.05" euler="{terrain.slope_deg} 0 0" material="grid"
          friction="{terrain.mu} 0.005 0.0001" priority="1"{sol} {_TERRAIN_COL} group="0"/>
{boxes}
    <body name="base" pos="0 0 {STAND_HEIGHT}">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{body_mass}" diaginertia="{ixx:.4e} {iyy:.4e} {izz:.4e}"/>
      <geom name="body" type="box" size="{bx} {by} {bz}" {_ROBOT_COL} group="1" rgba="0.25 0.5 0.3 1"/>
      {legs}
    </body>
  </worldbody>
{pairs}  <actuator>
{acts}
  </actuator>
</mujoco>
"""


def actuator_torque_limits(m) -> np.ndarray:
    """Per actuator of a compiled model, the largest joint torque it can exert (N m), read
    from the model: MuJoCo's actuator force is limited by the control range times the gain
    (a motor's force is gain * ctrl) where the control is limited and by the force range
    where the force is limited; the joint gets gear times that. inf when neither is."""
    lim = np.full(m.nu, np.inf)
    gear = np.abs(m.actuator_gear[:, 0])
    for a in range(m.nu):
        if m.actuator_ctrllimited[a]:
            lo, hi = m.actuator_ctrlrange[a]
            lim[a] = min(lim[a], max(abs(lo), abs(hi)) * abs(m.actuator_gainprm[a, 0]))
        if m.actuator_forcelimited[a]:
            lo, hi = m.actuator_forcerange[a]
            lim[a] = min(lim[a], max(abs(lo), abs(hi)))
    return lim * gear


# ----------------------------------------------------------------------------------------
# Leg kinematics (analytic, independent of MuJoCo): foot sphere centre <-> joint angles.
# ----------------------------------------------------------------------------------------

def _rotz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_MOUNT = {n: _rotz(math.radians(MOUNT_YAW_DEG[n])) for n in LEGS}


def leg_fk(leg: str, q: Sequence[float]) -> np.ndarray:
    """Foot sphere centre in the body frame for joint angles q = (yaw, pitch, knee)."""
    q0, q1, q2 = q
    r = L_COXA + L_FEMUR * math.cos(q1) + L_TIBIA * math.cos(q1 + q2)
    z = -L_FEMUR * math.sin(q1) - L_TIBIA * math.sin(q1 + q2)
    local = np.array([r * math.cos(q0), r * math.sin(q0), z])
    return np.asarray(HIPS[leg]) + _MOUNT[leg] @ local


def leg_ik(leg: str, p_body: Sequence[float]) -> np.ndarray:
    """Joint angles (yaw, pitch, knee), knee up, putting the foot sphere centre at p_body
    (body frame). Unreachable targets are clamped to the workspace boundary."""
    local = _MOUNT[leg].T @ (np.asarray(p_body, dtype=float) - np.asarray(HIPS[leg]))
    q0 = math.atan2(local[1], local[0])
    r = math.hypot(local[0], local[1]) - L_COXA
    z = local[2]
    d2 = r * r + z * z
    c2 = (d2 - L_FEMUR ** 2 - L_TIBIA ** 2) / (2 * L_FEMUR * L_TIBIA)
    c2 = min(1.0, max(-1.0, c2))
    q2 = math.acos(c2)
    q1 = math.atan2(-z, r) - math.atan2(L_TIBIA * math.sin(q2), L_FEMUR + L_TIBIA * math.cos(q2))
    return np.array([q0, q1, q2])


def nominal_foot_centre(leg: str, height: float = STAND_HEIGHT) -> np.ndarray:
    """Foot sphere centre (body frame) of the nominal stance at ``height``."""
    x, y = NOMINAL_FEET[leg]
    return np.array([x, y, -height + FOOT_RADIUS])
