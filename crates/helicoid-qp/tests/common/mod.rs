//! Shared fixtures: hexapod stance sets, terrain normals, feasible-by-construction demands.
#![allow(dead_code)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
use helicoid_qp::{cone, AllocatorConfig};
use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

pub const CAP: usize = 8;

/// Hexapod feet (m, body frame).
pub const HEXAPOD: [[f64; 3]; 6] = [
    [0.25, 0.15, -0.12],
    [0.0, 0.2, -0.12],
    [-0.25, 0.15, -0.12],
    [0.25, -0.15, -0.12],
    [0.0, -0.2, -0.12],
    [-0.25, -0.15, -0.12],
];

/// The hexapod standing on flat ground (normals +z), μ per foot, normal force in
/// [`normal_min`, 150] N.
pub fn hexapod_with_mu(mu: [f64; 6], normal_min: f64) -> ContactSet<CAP> {
    let mut set = ContactSet::new();
    for (p, m) in HEXAPOD.iter().zip(mu) {
        let mut c = Contact::at("foot", Vector3::from(*p)).unwrap();
        c.mu = m;
        c.normal_min = normal_min;
        c.normal_max = 150.0;
        set.push(c).unwrap();
    }
    set
}

/// Contacts at `points` with normals tilted by `tilt` (rad) about `axis`, limits
/// [fmin, fmax] N and friction `mu`.
pub fn contacts(
    points: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    mu: &[f64],
    fmin: f64,
    fmax: f64,
) -> ContactSet<CAP> {
    let mut set = ContactSet::new();
    for i in 0..points.len() {
        let mut c = Contact::at("foot", points[i]).unwrap();
        c.normal = normals[i];
        c.mu = mu[i];
        c.normal_min = fmin;
        c.normal_max = fmax;
        set.push(c).unwrap();
    }
    set
}

/// A slope normal: +z tilted by `angle` rad about the horizontal axis at `heading`.
pub fn slope_normal(angle: f64, heading: f64) -> Vector3<f64> {
    let axis = Vector3::new(heading.cos(), heading.sin(), 0.0);
    Rotation3::new(axis * angle) * Vector3::z()
}

/// A force strictly inside contact i's cone and limits: normal part `frac_n` of the
/// way from f_min to f_max, tangential part `frac_t` of the cone radius at angle `phi`.
pub fn inside_force(c: &Contact, frac_n: f64, frac_t: f64, phi: f64) -> Vector3<f64> {
    let (t1, t2) = helicoid_qp::cone::tangents(&c.normal);
    let fn_ = c.normal_min + frac_n * (c.normal_max - c.normal_min);
    let ft = frac_t * c.usable_mu() * fn_;
    c.normal * fn_ + (t1 * phi.cos() + t2 * phi.sin()) * ft
}

pub fn max_rel_residual(set: &ContactSet<CAP>, f: &Forces<CAP>, w: &Wrench) -> f64 {
    let r = set.resultant(f) - *w;
    let scale = set
        .iter()
        .zip(f)
        .map(|(c, v)| v.norm() * (1.0 + c.position.norm()))
        .sum::<f64>()
        .max(w.max_abs())
        .max(1.0);
    r.max_abs() / scale
}

/// Default settings with a budget large enough for a loaded test machine: these
/// tests are about answers, not time.
pub fn relaxed() -> AllocatorConfig {
    AllocatorConfig {
        time_budget_us: 1e6,
        ..AllocatorConfig::default()
    }
}

/// Clarabel alone (the exact path off) at tolerances 1e-10 with a budget no loaded
/// machine reaches.
pub fn tight_clarabel() -> AllocatorConfig {
    let mut c = AllocatorConfig::default();
    c.exact.enabled = false;
    c.solver.tol_feas = 1e-10;
    c.solver.tol_gap_abs = 1e-10;
    c.solver.tol_gap_rel = 1e-10;
    c.solver.max_iter = 200;
    c.time_budget_us = 1e6;
    c
}

/// Stance patterns of a hexapod: full, tripod, ripple (4 legs), and random subsets.
pub fn stance() -> impl Strategy<Value = [bool; 6]> {
    prop_oneof![
        Just([true; 6]),
        Just([true, false, true, false, true, false]),
        Just([false, true, false, true, false, true]),
        Just([true, true, false, true, false, true]),
        Just([false, true, true, true, true, false]),
        prop::array::uniform6(any::<bool>()).prop_filter("three or more", |s| s.iter().filter(|b| **b).count() >= 3),
    ]
}

#[derive(Debug)]
pub struct Case {
    pub set: ContactSet<CAP>,
    pub w: Wrench,
}

/// One leg of a generated case: slope (deg) and heading of its normal, μ, and where
/// its force sits inside the cone: normal part `frac_n` of the way from f_min to
/// f_max, tangential part `frac_t` of the cone radius at angle `phi`.
pub type Leg = (f64, f64, f64, f64, f64, f64);

/// The hexapod's feet (displaced by `jitter` per foot index, lateral offsets scaled by
/// `squeeze`, 1 = as built), limits [fmin, fmax] N, and the demand G F of forces
/// placed by `legs`: feasible by construction.
pub fn build_case(st: [bool; 6], legs: &[Leg], jitter: [f64; 3], squeeze: f64, fmin: f64, fmax: f64) -> Case {
    let mut set = ContactSet::new();
    let mut f = [Vector3::zeros(); CAP];
    for (i, (p, l)) in HEXAPOD.iter().zip(legs).enumerate() {
        let mut pos = Vector3::from(*p) + Vector3::from(jitter) * (i as f64 - 2.5);
        pos.y *= squeeze;
        let mut c = Contact::at("foot", pos).unwrap();
        c.normal = slope_normal(l.0.to_radians(), l.1);
        c.mu = l.2;
        c.normal_min = fmin;
        c.normal_max = fmax;
        c.in_contact = st[i];
        f[i] = if st[i] {
            inside_force(&c, l.3, l.4, l.5)
        } else {
            Vector3::zeros()
        };
        set.push(c).unwrap();
    }
    let w = set.resultant(&f);
    Case { set, w }
}

/// A leg with its normal tilted up to 35° at any heading, μ in `mu`, and its force at
/// `frac_n` and `frac_t` (see [`Leg`]) drawn from the given ranges.
pub fn leg_in(
    mu: std::ops::Range<f64>,
    frac_n: std::ops::Range<f64>,
    frac_t: std::ops::Range<f64>,
) -> impl Strategy<Value = Leg> {
    (
        0.0..35f64,
        0.0..std::f64::consts::TAU,
        mu,
        frac_n,
        frac_t,
        0.0..std::f64::consts::TAU,
    )
}

/// Hexapod with per-foot slopes up to 35°, μ in [0.2, 1.2], limits [2, 150] N, and a
/// demand built from forces strictly inside the cones: feasible by construction.
pub fn feasible_case() -> impl Strategy<Value = Case> {
    (
        stance(),
        prop::collection::vec(leg_in(0.2..1.2, 0.05..0.95, 0.0..0.95), 6),
        prop::array::uniform3(-0.03..0.03f64),
    )
        .prop_map(|(st, legs, jitter)| build_case(st, &legs, jitter, 1.0, 2.0, 150.0))
}

pub fn stance_contacts(set: &ContactSet<CAP>) -> Vec<Contact> {
    set.iter().filter(|c| c.in_contact).copied().collect()
}

pub fn eq_forces(set: &ContactSet<CAP>, w: &Wrench) -> Vec<Vector3<f64>> {
    let mut f = [Vector3::zeros(); CAP];
    EquilibratingOperator::new(set).field(w, &mut f).unwrap();
    set.iter()
        .zip(f)
        .filter(|(c, _)| c.in_contact)
        .map(|(_, f)| f)
        .collect()
}

/// What a fresh Clarabel solve of the problem gave.
pub struct Reference {
    /// The stance forces in stance order, N.
    pub x: Vec<f64>,
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's absolute duality gap at its answer (primal minus dual cost).
    pub gap: f64,
    /// Clarabel's dual variables z: the equality rows first (6), then the limits
    /// (2 per stance contact), the cones (3 per stance contact) and the joint torques
    /// (6 per stance contact with a leg).
    pub z: Vec<f64>,
}

/// The full 3n-variable program, written here from the problem statement (not from
/// the allocator's code), built from triplets and solved by a fresh Clarabel solver
/// with `settings`. The variables are the body-frame forces; a stance contact with a
/// leg adds, for each joint k, (J e_k)ᵀ F ≤ τ_max,k and −(J e_k)ᵀ F ≤ τ_max,k.
pub fn fresh_solve(set: &ContactSet<CAP>, w: &Wrench, settings: DefaultSettings<f64>) -> Reference {
    let cs = stance_contacts(set);
    let n = cs.len();
    let f_eq = eq_forces(set, w);
    let nx = 3 * n;
    let p = CscMatrix::identity(nx);
    let q: Vec<f64> = f_eq.iter().flat_map(|f| [-f.x, -f.y, -f.z]).collect();
    let (mut ri, mut ci, mut v) = (vec![], vec![], vec![]);
    let legs: Vec<usize> = (0..n).filter(|&i| cs[i].leg.is_some()).collect();
    let m = 6 + 5 * n + 6 * legs.len();
    let mut b = vec![0.0; m];
    b[..3].copy_from_slice(w.force.as_slice());
    b[3..6].copy_from_slice(w.torque.as_slice());
    let mut push = |r: usize, c: usize, x: f64| {
        ri.push(r);
        ci.push(c);
        v.push(x);
    };
    for (i, c) in cs.iter().enumerate() {
        let sk = c.position.cross_matrix();
        let (t1, t2) = cone::tangents(&c.normal);
        for k in 0..3 {
            let col = 3 * i + k;
            push(k, col, 1.0);
            for r in 0..3 {
                push(3 + r, col, sk[(r, k)]);
            }
            push(6 + 2 * i, col, -c.normal[k]);
            push(7 + 2 * i, col, c.normal[k]);
            let base = 6 + 2 * n + 3 * i;
            push(base, col, -c.usable_mu() * c.normal[k]);
            push(base + 1, col, -t1[k]);
            push(base + 2, col, -t2[k]);
        }
        b[6 + 2 * i] = -c.normal_min;
        b[7 + 2 * i] = c.normal_max;
    }
    for (l, &i) in legs.iter().enumerate() {
        let leg = cs[i].leg.unwrap();
        for k in 0..3 {
            let row = 6 + 5 * n + 6 * l + 2 * k;
            for comp in 0..3 {
                push(row, 3 * i + comp, leg.jacobian[(comp, k)]);
                push(row + 1, 3 * i + comp, -leg.jacobian[(comp, k)]);
            }
            b[row] = leg.torque_max[k];
            b[row + 1] = leg.torque_max[k];
        }
    }
    let a = CscMatrix::new_from_triplets(m, nx, ri, ci, v);
    let mut cones = vec![SupportedConeT::ZeroConeT(6), SupportedConeT::NonnegativeConeT(2 * n)];
    cones.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
    if !legs.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(6 * legs.len()));
    }
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    Reference {
        x: solver.solution.x.clone(),
        status: solver.solution.status,
        iterations: solver.info.iterations,
        gap: solver.info.gap_abs,
        z: solver.solution.z.clone(),
    }
}

/// `fresh_solve`'s stance-ordered solution as forces indexed like the contacts.
pub fn by_contact(set: &ContactSet<CAP>, x: &[f64]) -> Forces<CAP> {
    let mut f = [Vector3::zeros(); CAP];
    let mut k = 0;
    for (i, c) in set.iter().enumerate() {
        if c.in_contact {
            f[i] = Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
            k += 1;
        }
    }
    f
}

/// The Jacobian of a three-joint insect leg (coxa yaw at `hip` about +z, femur and
/// tibia pitch about the horizontal axis a = z × u across the leg, u the horizontal
/// direction from hip to foot, the knee `knee_up` m above the point halfway from
/// hip to foot): column k is a_k × (foot − o_k), so (Jᵀ F)_k = a_k · ((foot − o_k) × F),
/// the moment of F about joint k's axis, m.
pub fn insect_leg(hip: Vector3<f64>, foot: Vector3<f64>, knee_up: f64) -> Matrix3<f64> {
    let d = foot - hip;
    let u = Vector3::new(d.x, d.y, 0.0).normalize();
    let a = Vector3::z().cross(&u);
    let knee = hip + Vector3::new(d.x, d.y, 0.0) * 0.5 + Vector3::new(0.0, 0.0, knee_up);
    Matrix3::from_columns(&[Vector3::z().cross(&d), a.cross(&d), a.cross(&(foot - knee))])
}

/// The hip of the hexapod's foot `p`: `inset` of the way from the foot towards the
/// body's long axis, at height 0.
pub fn hip_of(p: &Vector3<f64>, inset: f64) -> Vector3<f64> {
    Vector3::new(p.x, p.y * (1.0 - inset), 0.0)
}

/// `set` with an insect leg ([`insect_leg`], hips [`hip_of`] `inset`) on every contact,
/// its joints limited to `tau_max[i]` N·m.
pub fn with_legs(set: &ContactSet<CAP>, inset: f64, tau_max: &[Vector3<f64>]) -> ContactSet<CAP> {
    let mut out = *set;
    for (i, (c, tau)) in set.iter().zip(tau_max).enumerate() {
        let j = insect_leg(hip_of(&c.position, inset), c.position, 0.08);
        out.set_leg(i, Some(helicoid::Leg::new(j, *tau))).unwrap();
    }
    out
}

/// KKT conditions of min ½‖F − F_eq‖² s.t. G F = w, limits, cones, rebuilt from the
/// contacts in Clarabel's variables, the contact-frame components y_i = Rᵢᵀ F_i with
/// Rᵢ = (t1, t2, n) from `cone::tangents`: stationarity, dual feasibility and
/// complementarity, to `tol`; with the joint-torque rows of contacts with a leg (and
/// the inactive ones, whose multipliers must vanish, of those without).
pub fn check_kkt(
    alloc: &helicoid_qp::Allocator<CAP>,
    set: &ContactSet<CAP>,
    w: &Wrench,
    out: &helicoid_qp::Allocation<CAP>,
    tol: f64,
) {
    let n = alloc.contacts();
    let (x, z, _s) = alloc.last_dual(false);
    let op = EquilibratingOperator::new(set);
    let mut f_eq = [Vector3::zeros(); CAP];
    op.field(w, &mut f_eq).unwrap();
    let z_eq = Vector3::new(z[0], z[1], z[2]);
    let z_tq = Vector3::new(z[3], z[4], z[5]);
    let scale = 1.0 + f_eq.iter().map(|v| v.amax()).fold(0.0, f64::max);
    for (i, c) in set.iter().enumerate() {
        let y = Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
        if !c.in_contact {
            assert!(y.norm() < tol * scale, "swing force {y:?}");
            continue;
        }
        let (t1, t2) = cone::tangents(&c.normal);
        let rot = nalgebra::Matrix3::from_columns(&[t1, t2, c.normal]);
        let f = rot * y;
        assert!((f - out.forces[i]).norm() < 1e-12 * scale);
        let (zlo, zhi) = (z[6 + 2 * i], z[7 + 2 * i]);
        let base = 6 + 2 * n + 3 * i;
        let (z0, z1, z2) = (z[base], z[base + 1], z[base + 2]);
        let mu = c.usable_mu();
        // Column of contact i in the equality rows: G Rᵢ = [Rᵢ; skew(r_i) Rᵢ], so its
        // transpose applied to z is Rᵢᵀ (z_F + (skew r_i)ᵀ z_T) = Rᵢᵀ (z_F + z_T × r_i).
        let g_t = rot.transpose() * (z_eq + z_tq.cross(&c.position));
        // Limit rows −y_n, +y_n; cone rows −(μ y_n, y_t1, y_t2).
        let limits_and_cone = Vector3::new(-z1, -z2, -zlo + zhi - mu * z0);
        // Torque rows: Σ_k (z₊ − z₋)_k Rᵢᵀ J e_k = Rᵢᵀ J (z₊ − z₋).
        let tzv = &z[6 + 5 * n + 6 * i..6 + 5 * n + 6 * i + 6];
        let torque = match &c.leg {
            Some(leg) => {
                rot.transpose() * leg.jacobian * Vector3::new(tzv[0] - tzv[1], tzv[2] - tzv[3], tzv[4] - tzv[5])
            }
            None => Vector3::zeros(),
        };
        let stat = (y - rot.transpose() * f_eq[i]) + g_t + limits_and_cone + torque;
        assert!(stat.amax() < tol * scale, "stationarity at {i}: {stat:?}");
        // Dual feasibility: z in the dual cones (SOC is self-dual).
        assert!(zlo >= -tol && zhi >= -tol);
        assert!(z0 >= (z1 * z1 + z2 * z2).sqrt() - tol * scale, "dual cone at {i}");
        // Complementarity.
        let fn_ = y.z;
        assert!((fn_ - c.normal.dot(&f)).abs() < 1e-12 * scale);
        assert!((zlo * (fn_ - c.normal_min)).abs() < tol * scale * scale);
        assert!((zhi * (c.normal_max - fn_)).abs() < tol * scale * scale);
        let sz = mu * fn_ * z0 + y.x * z1 + y.y * z2;
        assert!(sz.abs() < tol * scale * scale, "cone complementarity at {i}: {sz:e}");
        // Joint torques: rows ±(J e_k)ᵀ F ≤ τ_max,k after the cones, six per contact.
        let tz = &z[6 + 5 * n + 6 * i..6 + 5 * n + 6 * i + 6];
        assert!(tz.iter().all(|z| *z >= -tol), "torque multipliers at {i}: {tz:?}");
        match &c.leg {
            Some(leg) => {
                let t = leg.jacobian.tr_mul(&f);
                for k in 0..3 {
                    let tscale = scale * (1.0 + leg.torque_max[k]);
                    assert!(
                        (tz[2 * k] * (leg.torque_max[k] - t[k])).abs() < tol * tscale * scale,
                        "torque complementarity at {i}/{k}"
                    );
                    assert!(
                        (tz[2 * k + 1] * (leg.torque_max[k] + t[k])).abs() < tol * tscale * scale,
                        "torque complementarity at {i}/{k}"
                    );
                }
            }
            None => assert!(
                tz.iter().all(|z| z.abs() < tol * scale),
                "inactive torque rows at {i}: {tz:?}"
            ),
        }
    }
}

/// The hexapod standing upright with a 400 N body (a heavy payload), every leg's hip
/// 0.6 of the way in from its foot (long lever arms: 0.09-0.12 m horizontally), the
/// joints limited to 30 N·m except the left middle leg's, at 5 N·m.
pub fn heavy_body() -> (ContactSet<CAP>, Wrench) {
    let base = hexapod_with_mu([0.6; 6], 2.0);
    let mut tau = vec![Vector3::repeat(30.0); 6];
    tau[1] = Vector3::repeat(5.0);
    let mut set = with_legs(&base, 0.6, &tau);
    for i in 0..6 {
        set.set_normal_range(i, 2.0, 300.0).unwrap();
    }
    (set, Wrench::new(Vector3::new(0.0, 0.0, 400.0), Vector3::zeros()))
}

/// ½ Σ ‖F_i − F_eq,i‖² over the stance contacts.
pub fn objective(set: &ContactSet<CAP>, w: &Wrench, f: &Forces<CAP>) -> f64 {
    let mut f_eq = [Vector3::zeros(); CAP];
    EquilibratingOperator::new(set).field(w, &mut f_eq).unwrap();
    set.iter()
        .zip(f.iter().zip(&f_eq))
        .filter(|(c, _)| c.in_contact)
        .map(|(_, (a, b))| 0.5 * (a - b).norm_squared())
        .sum()
}

/// Largest joint-torque violation over the stance contacts with a leg, relative to each
/// limit (≤ 0 when every joint holds).
pub fn worst_torque(set: &ContactSet<CAP>, f: &Forces<CAP>) -> f64 {
    set.iter()
        .zip(f)
        .filter(|(c, _)| c.in_contact)
        .filter_map(|(c, f)| {
            let leg = c.leg.as_ref()?;
            Some(
                (leg.jacobian.tr_mul(f).abs() - leg.torque_max)
                    .component_div(&leg.torque_max)
                    .max(),
            )
        })
        .fold(f64::NEG_INFINITY, f64::max)
}
