//! Shared fixtures: hexapod stance sets, terrain normals, feasible-by-construction demands.
#![allow(dead_code)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
use helicoid_qp::{cone, AllocatorConfig};
use nalgebra::{Rotation3, Vector3};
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
    /// (2 per stance contact) and the cones (3 per stance contact).
    pub z: Vec<f64>,
}

/// The full 3n-variable program, written here from the problem statement (not from
/// the allocator's code), built from triplets and solved by a fresh Clarabel solver
/// with `settings`.
pub fn fresh_solve(set: &ContactSet<CAP>, w: &Wrench, settings: DefaultSettings<f64>) -> Reference {
    let cs = stance_contacts(set);
    let n = cs.len();
    let f_eq = eq_forces(set, w);
    let nx = 3 * n;
    let p = CscMatrix::identity(nx);
    let q: Vec<f64> = f_eq.iter().flat_map(|f| [-f.x, -f.y, -f.z]).collect();
    let (mut ri, mut ci, mut v) = (vec![], vec![], vec![]);
    let mut b = vec![0.0; 6 + 5 * n];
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
    let a = CscMatrix::new_from_triplets(6 + 5 * n, nx, ri, ci, v);
    let mut cones = vec![SupportedConeT::ZeroConeT(6), SupportedConeT::NonnegativeConeT(2 * n)];
    cones.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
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
