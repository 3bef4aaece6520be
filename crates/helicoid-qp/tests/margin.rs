//! The friction-margin objective (`objective: max_margin`, `crate::margin`): its answers
//! meet the wrench, the limits and the cones; their margin is at least the
//! minimum-interaction answer's, strictly more on a sideways slope where that answer parks
//! the uphill feet on their cone edge; the margin is the largest there is (a bisection over
//! m with feasibility programs built here) and the forces are those of the program written
//! here from its statement and solved by a fresh Clarabel solver; modes switch live.

mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use common::*;
use helicoid::{ContactSet, EquilibratingOperator, Forces, Wrench};
use helicoid_qp::{cone, margin, Allocation, Allocator, AllocatorConfig, Objective, Stage, Status};
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;

fn config(objective: Objective, weight: f64) -> AllocatorConfig {
    AllocatorConfig {
        objective,
        margin_weight: weight,
        ..relaxed()
    }
}

/// The field of `w` on `set`.
fn field(set: &ContactSet<CAP>, w: &Wrench) -> Forces<CAP> {
    let mut f = [Vector3::zeros(); CAP];
    EquilibratingOperator::new(set).field(w, &mut f).unwrap();
    f
}

/// The documented reference loads, computed here from their rule (not by the crate).
fn loads_by_rule(set: &ContactSet<CAP>, f_eq: &Forces<CAP>) -> Vec<f64> {
    let stance: Vec<usize> = (0..set.len()).filter(|&i| set.get(i).unwrap().in_contact).collect();
    let mean = stance
        .iter()
        .map(|&i| set.get(i).unwrap().normal.dot(&f_eq[i]).max(0.0))
        .sum::<f64>()
        / stance.len() as f64;
    (0..set.len())
        .map(|i| {
            let c = set.get(i).unwrap();
            if !c.in_contact {
                return 0.0;
            }
            let x = c.normal.dot(&f_eq[i]).max(c.normal_min).max(0.1 * mean);
            // A leg: at most the normal force its joints allow along n, f |(Jᵀn)_k| ≤ τ_k.
            let cap = c.leg.map_or(f64::INFINITY, |leg| {
                (0..3)
                    .map(|k| leg.torque_max[k] / leg.jacobian.column(k).dot(&c.normal).abs())
                    .fold(f64::INFINITY, f64::min)
            });
            x.min(c.normal_max).min(cap).max(0.0)
        })
        .collect()
}

/// A tangent basis of its own (not `cone::tangents`).
fn basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.6 { Vector3::x() } else { Vector3::y() };
    let t1 = n.cross(&a).normalize();
    (t1, n.cross(&t1))
}

/// The margin constraints in body-frame variables (F_i of the stance contacts, then m when
/// `m` is None) from the problem statement: G F = w, limits, and per contact
/// ‖F_t‖ ≤ μ s (n·F) − m μ s N_i (with m fixed at `m` when given, or the cone scaled by
/// `util`: ‖F_t‖ ≤ util μ s n·F), then for each stance contact with a leg the joint
/// torques ±(Jᵀ F)_k ≤ τ_max,k. Returns (A, b, cones, variable count).
fn constraints(
    set: &ContactSet<CAP>,
    w: &Wrench,
    loads: &[f64],
    m: Option<f64>,
    util: f64,
) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>, usize) {
    let cs: Vec<(usize, helicoid::Contact)> = set.iter().copied().enumerate().filter(|(_, c)| c.in_contact).collect();
    let n = cs.len();
    let free_m = m.is_none();
    let nx = 3 * n + usize::from(free_m);
    let (mut ri, mut ci, mut v) = (vec![], vec![], vec![]);
    let mut push = |r: usize, c: usize, x: f64| {
        ri.push(r);
        ci.push(c);
        v.push(x);
    };
    let extra = if free_m { 2 } else { 0 };
    let legs: Vec<usize> = (0..n).filter(|&k| cs[k].1.leg.is_some()).collect();
    let cone_rows = 6 + 2 * n + extra + 3 * n;
    let rows = cone_rows + 6 * legs.len();
    let mut b = vec![0.0; rows];
    b[..3].copy_from_slice(w.force.as_slice());
    b[3..6].copy_from_slice(w.torque.as_slice());
    for (k, (i, c)) in cs.iter().enumerate() {
        let sk = c.position.cross_matrix();
        let (t1, t2) = basis(&c.normal);
        let mus = c.usable_mu();
        let base = 6 + 2 * n + extra + 3 * k;
        for j in 0..3 {
            let col = 3 * k + j;
            push(j, col, 1.0);
            for r in 0..3 {
                push(3 + r, col, sk[(r, j)]);
            }
            push(6 + 2 * k, col, -c.normal[j]);
            push(7 + 2 * k, col, c.normal[j]);
            push(base, col, -util * mus * c.normal[j]);
            push(base + 1, col, -t1[j]);
            push(base + 2, col, -t2[j]);
        }
        b[6 + 2 * k] = -c.normal_min;
        b[7 + 2 * k] = c.normal_max;
        match m {
            Some(m) => b[base] = -m * mus * loads[*i],
            None => push(base, 3 * n, mus * loads[*i]),
        }
    }
    for (l, &k) in legs.iter().enumerate() {
        let leg = cs[k].1.leg.unwrap();
        for joint in 0..3 {
            let row = cone_rows + 6 * l + 2 * joint;
            // (Jᵀ F)_joint = Σ_j J[j][joint] F_j.
            for j in 0..3 {
                push(row, 3 * k + j, leg.jacobian[(j, joint)]);
                push(row + 1, 3 * k + j, -leg.jacobian[(j, joint)]);
            }
            b[row] = leg.torque_max[joint];
            b[row + 1] = leg.torque_max[joint];
        }
    }
    if free_m {
        push(6 + 2 * n, 3 * n, -1.0);
        push(7 + 2 * n, 3 * n, 1.0);
        b[7 + 2 * n] = 1.0;
    }
    let a = CscMatrix::new_from_triplets(rows, nx, ri, ci, v);
    let mut cones = vec![
        SupportedConeT::ZeroConeT(6),
        SupportedConeT::NonnegativeConeT(2 * n + extra),
    ];
    cones.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
    if !legs.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(6 * legs.len()));
    }
    (a, b, cones, nx)
}

fn settings() -> clarabel::solver::DefaultSettings<f64> {
    let mut s = helicoid_qp::clarabel_settings(&tight_clarabel().solver);
    s.max_iter = 200;
    s
}

fn feasible(set: &ContactSet<CAP>, w: &Wrench, loads: &[f64], m: Option<f64>, util: f64) -> bool {
    let (a, b, cones, nx) = constraints(set, w, loads, m, util);
    let p = CscMatrix::zeros((nx, nx));
    let mut s = DefaultSolver::new(&p, &vec![0.0; nx], &a, &b, &cones, settings()).unwrap();
    s.solve();
    matches!(s.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// The largest m with a feasible force set, by bisection to 1e-5.
fn largest_margin(set: &ContactSet<CAP>, w: &Wrench, loads: &[f64]) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    assert!(feasible(set, w, loads, Some(0.0), 1.0), "the demand is infeasible");
    if feasible(set, w, loads, Some(1.0), 1.0) {
        return 1.0;
    }
    while hi - lo > 1e-5 {
        let mid = 0.5 * (lo + hi);
        if feasible(set, w, loads, Some(mid), 1.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The smallest achievable largest utilisation (the quasi-convex problem the margin
/// program stands in for), by bisection over u to 1e-5.
fn smallest_max_utilization(set: &ContactSet<CAP>, w: &Wrench) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-5 {
        let mid = 0.5 * (lo + hi);
        if feasible(set, w, &[0.0; CAP], Some(0.0), mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The margin program from its statement, body-frame variables, unscaled objective
/// −α m + ½‖F − F_eq‖²/S², solved by a fresh solver: the forces indexed like the contacts
/// and m.
fn fresh_margin(set: &ContactSet<CAP>, w: &Wrench, alpha: f64) -> (Forces<CAP>, f64) {
    let f_eq = field(set, w);
    let loads = loads_by_rule(set, &f_eq);
    let s2 = loads.iter().map(|l| l * l).sum::<f64>().max(1.0);
    let (a, b, cones, nx) = constraints(set, w, &loads, None, 1.0);
    let n = (nx - 1) / 3;
    let stance: Vec<usize> = (0..set.len()).filter(|&i| set.get(i).unwrap().in_contact).collect();
    let mut q = vec![0.0; nx];
    for (k, &i) in stance.iter().enumerate() {
        for j in 0..3 {
            q[3 * k + j] = -f_eq[i][j] / s2;
        }
    }
    q[3 * n] = -alpha;
    let mut diag = vec![1.0 / s2; 3 * n];
    diag.push(0.0);
    let p = CscMatrix::new(nx, nx, (0..=nx).collect(), (0..nx).collect(), diag);
    let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, settings()).unwrap();
    s.solve();
    assert_eq!(s.solution.status, SolverStatus::Solved);
    let mut f = [Vector3::zeros(); CAP];
    for (k, &i) in stance.iter().enumerate() {
        f[i] = Vector3::new(s.solution.x[3 * k], s.solution.x[3 * k + 1], s.solution.x[3 * k + 2]);
    }
    (f, s.solution.x[3 * n])
}

/// A tripod (or the whole hexapod) standing across a slope of `deg` degrees, μ `mu`, seen in
/// a level body frame: every normal tilted about x, the feet on the slope plane, the body's
/// weight 196.2 N acting 0.12 m above the feet's plane (the demand's moment about the frame
/// origin follows).
fn sideways_slope(deg: f64, mu: f64, stance: [bool; 6]) -> (ContactSet<CAP>, Wrench) {
    let tilt = Rotation3::from_axis_angle(&Vector3::x_axis(), deg.to_radians());
    let mut set = ContactSet::new();
    for (p, st) in HEXAPOD.iter().zip(stance) {
        let mut c = helicoid::Contact::at("foot", tilt * Vector3::from(*p)).unwrap();
        c.normal = tilt * Vector3::z();
        c.mu = mu;
        c.normal_min = 2.0;
        c.normal_max = 150.0;
        c.in_contact = st;
        set.push(c).unwrap();
    }
    // Weight through the body origin (0.12 m above the feet along the slope normal),
    // shifted 2 cm downhill as a body leaning into the slope would not be.
    let com = tilt * Vector3::new(0.0, -0.02, 0.0);
    let q = Vector3::new(0.0, 0.0, 196.2);
    (set, Wrench::new(q, com.cross(&q)))
}

const TRIPOD: [bool; 6] = [true, false, true, false, true, false];

fn max_util(out: &Allocation<CAP>) -> f64 {
    out.utilization.iter().copied().fold(0.0, f64::max)
}

fn assert_meets_everything(set: &ContactSet<CAP>, w: &Wrench, out: &Allocation<CAP>, what: &str) {
    assert!(max_rel_residual(set, &out.forces, w) < 1e-6, "{what}: residual");
    for (i, c) in set.iter().enumerate() {
        if c.in_contact {
            let v = cone::violation(c, &out.forces[i]);
            assert!(v <= 1e-6 * c.normal_max, "{what}: contact {i} violates by {v} N");
        } else {
            assert_eq!(out.forces[i], Vector3::zeros());
        }
    }
}

/// On the sideways slope the minimum-interaction answer has a foot on its cone edge; the
/// margin answer keeps every foot inside, meets everything, has the largest margin there
/// is (bisection) and is the program's answer (fresh solver).
#[test]
fn sideways_slope_margin_beats_minimum_interaction() {
    for stance in [TRIPOD, [true; 6]] {
        let (set, w) = sideways_slope(18.0, 0.45, stance);
        let f_eq = field(&set, &w);
        let loads = margin::reference_loads(&set, &f_eq);
        let rule = loads_by_rule(&set, &f_eq);
        for (i, (l, r)) in loads.iter().zip(&rule).enumerate() {
            assert!((l - r).abs() < 1e-12, "reference load {i}");
        }
        let mut min_int: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
        let mut max_m: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
        let (mut a, mut b) = (Allocation::default(), Allocation::default());
        let ra = min_int.allocate(&set, &w, &mut a).unwrap();
        let rb = max_m.allocate(&set, &w, &mut b).unwrap();
        assert_eq!(ra.status, Status::Solved, "{ra:?}");
        assert_eq!((rb.status, rb.stage), (Status::Solved, Stage::Margin), "{rb:?}");
        assert_eq!(rb.stage.as_str(), "margin");
        assert_meets_everything(&set, &w, &a, "min_interaction");
        assert_meets_everything(&set, &w, &b, "max_margin");
        let (ma, mb) = (
            margin::friction_margin(&set, &loads, &a.forces),
            margin::friction_margin(&set, &loads, &b.forces),
        );
        println!(
            "stance {stance:?}: field util max {:.4}; min_interaction util max {:.4}, margin {ma:.4}; \
             max_margin util max {:.4}, margin {mb:.4}, m {:.4}",
            f_eq.iter()
                .zip(set.iter())
                .filter(|(_, c)| c.in_contact)
                .map(|(f, c)| cone::utilization(c, f))
                .fold(0.0, f64::max),
            max_util(&a),
            max_util(&b),
            max_m.last_margin()
        );
        assert!(
            max_util(&a) > 1.0 - 1e-6,
            "min_interaction parks a foot on its cone edge"
        );
        assert!(ma < 1e-5, "so its margin is zero: {ma}");
        assert!(mb > ma + 0.05, "margin {mb} vs {ma}");
        assert!(max_util(&b) < max_util(&a) - 0.05);
        // m is the forces' margin, and the largest there is.
        assert!(
            (max_m.last_margin() - mb).abs() < 1e-5,
            "{} vs {mb}",
            max_m.last_margin()
        );
        let best = largest_margin(&set, &w, &rule);
        assert!((mb - best).abs() < 2e-5, "margin {mb}, largest feasible {best}");
        // The quasi-convex optimum it stands in for: the smallest largest utilisation.
        let u_star = smallest_max_utilization(&set, &w);
        println!(
            "  smallest achievable max utilisation {u_star:.4}; the margin answer's {:.4}",
            max_util(&b)
        );
        assert!(max_util(&b) >= u_star - 1e-4);
        // The program from its statement, by a fresh solver: the same forces and m.
        let (f, m) = fresh_margin(&set, &w, 1.0);
        let d = (0..6).map(|i| (f[i] - b.forces[i]).amax()).fold(0.0, f64::max);
        assert!(d < 1e-3, "forces differ by {d} N");
        assert!((m - max_m.last_margin()).abs() < 1e-5);
    }
}

/// Flat ground, upright: the field carries no tangential force, reaches m = 1 and is the
/// margin answer.
#[test]
fn upright_on_flat_ground_is_the_field() {
    let set = hexapod_with_mu([0.6; 6], 2.0);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
    let mut alloc: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Solved, Stage::Margin));
    let f_eq = field(&set, &w);
    for (f, e) in out.forces.iter().zip(&f_eq) {
        assert!((f - e).amax() < 1e-4, "{f:?} vs {e:?}");
    }
    assert!((alloc.last_margin() - 1.0).abs() < 1e-6);
}

/// The blend: a smaller margin weight gives a smaller interaction norm and a smaller
/// margin, towards the minimum-interaction answer.
#[test]
fn margin_weight_blends_towards_minimum_interaction() {
    let (set, w) = sideways_slope(18.0, 0.45, TRIPOD);
    let f_eq = field(&set, &w);
    let loads = margin::reference_loads(&set, &f_eq);
    let mut min_int: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
    let mut reference = Allocation::default();
    min_int.allocate(&set, &w, &mut reference).unwrap();
    let norm = |o: &Allocation<CAP>| {
        (0..6)
            .map(|i| (o.forces[i] - f_eq[i]).norm_squared())
            .sum::<f64>()
            .sqrt()
    };
    let mut alloc: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1e3)).unwrap();
    let mut out = Allocation::default();
    let (mut last_norm, mut last_margin) = (f64::INFINITY, f64::INFINITY);
    let mut intermediate = false;
    for weight in [1e3, 1.0, 0.1, 0.05, 0.03, 0.02, 0.01, 1e-3] {
        alloc.update_config(&config(Objective::MaxMargin, weight)).unwrap();
        let r = alloc.allocate(&set, &w, &mut out).unwrap();
        assert_eq!(r.stage, Stage::Margin);
        assert_meets_everything(&set, &w, &out, "blend");
        let (nm, m) = (norm(&out), margin::friction_margin(&set, &loads, &out.forces));
        println!("margin_weight {weight}: interaction norm {nm:.4} N, margin {m:.4}");
        assert!(nm <= last_norm + 1e-4 && m <= last_margin + 1e-5, "{weight}: {nm} {m}");
        intermediate |= m > 0.02 && m < 0.25;
        (last_norm, last_margin) = (nm, m);
    }
    assert!(intermediate, "some weight gives a margin between none and the largest");
    // At 1e-3 the answer is within a few newtons of the minimum-interaction one.
    let d = (0..6)
        .map(|i| (out.forces[i] - reference.forces[i]).amax())
        .fold(0.0, f64::max);
    assert!(d < 0.5, "{d} N from the minimum-interaction answer");
    assert!(last_norm < norm(&reference) + 0.5);
}

/// Live switching through `update_config`: each mode's answer is what an allocator built
/// in that mode gives, on the next allocation, both ways.
#[test]
fn objective_switches_live() {
    let (set, w) = sideways_slope(18.0, 0.45, TRIPOD);
    let mut live: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
    let mut fresh_margin_alloc: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
    let mut fresh_min: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
    let (mut a, mut b) = (Allocation::default(), Allocation::default());
    let r = live.allocate(&set, &w, &mut a).unwrap();
    assert!(matches!(r.stage, Stage::Exact | Stage::Primary), "{r:?}");
    live.update_config(&config(Objective::MaxMargin, 1.0)).unwrap();
    assert_eq!(live.config().objective, Objective::MaxMargin);
    let r = live.allocate(&set, &w, &mut a).unwrap();
    assert_eq!(r.stage, Stage::Margin);
    fresh_margin_alloc.allocate(&set, &w, &mut b).unwrap();
    assert_eq!(a.forces, b.forces, "the same program and data give the same answer");
    // Back: the minimum-interaction answer again.
    live.update_config(&config(Objective::MinInteraction, 1.0)).unwrap();
    let r = live.allocate(&set, &w, &mut a).unwrap();
    assert!(matches!(r.stage, Stage::Exact | Stage::Primary), "{r:?}");
    fresh_min.allocate(&set, &w, &mut b).unwrap();
    let d = (0..6).map(|i| (a.forces[i] - b.forces[i]).amax()).fold(0.0, f64::max);
    assert!(d < 1e-6, "{d}");
    // A bad weight is refused and changes nothing.
    assert!(live.update_config(&config(Objective::MaxMargin, 0.0)).is_err());
    assert_eq!(live.config().objective, Objective::MinInteraction);
    // The cones off: the field, whatever the objective.
    let mut off = config(Objective::MaxMargin, 1.0);
    off.friction_cones = false;
    live.update_config(&off).unwrap();
    let r = live.allocate(&set, &w, &mut a).unwrap();
    assert_eq!((r.status, r.stage), (Status::FastPath, Stage::Field));
}

/// A demand no force set meets (pulling the robot down): the degraded stage answers, in
/// max_margin mode as in min_interaction mode; a rank-deficient stance too.
#[test]
fn infeasible_demands_degrade() {
    let set = hexapod_with_mu([0.6; 6], 2.0);
    let pull = Wrench::new(Vector3::new(0.0, 0.0, -50.0), Vector3::zeros());
    let mut alloc: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &pull, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
    assert!(matches!(r.solver_status, Some(SolverStatus::Solved)));
    let mut two = set;
    for i in 2..6 {
        two.set_stance(i, false).unwrap();
    }
    let w = Wrench::new(Vector3::new(0.0, 0.0, 100.0), Vector3::zeros());
    let r = alloc.allocate(&two, &w, &mut out).unwrap();
    assert_eq!(r.stage, Stage::Degraded, "{r:?}");
}

/// With a budget of two iterations the margin program is cut short: a fallback answers,
/// inside every cone and limit.
#[test]
fn margin_timeouts_fall_back() {
    let (set, w) = sideways_slope(18.0, 0.45, TRIPOD);
    let mut cfg = config(Objective::MaxMargin, 1.0);
    cfg.iteration_budget = 2;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Timeout, Stage::Fallback), "{r:?}");
    assert!(r.iterations <= 2);
    assert!(r.max_violation <= 1e-6 * 150.0, "{r:?}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// On random feasible cases (slopes to 35°, μ 0.2-1.2, any stance of three or more):
    /// the margin answer meets everything and its margin is never below the
    /// minimum-interaction answer's (nor below 0).
    #[test]
    fn margin_answers_are_feasible_and_no_worse(case in feasible_case(), weight in prop_oneof![Just(1.0), 1e-3..1e3f64]) {
        let mut min_int: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
        let mut max_m: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, weight)).unwrap();
        let (mut a, mut b) = (Allocation::default(), Allocation::default());
        let ra = min_int.allocate(&case.set, &case.w, &mut a).unwrap();
        let rb = max_m.allocate(&case.set, &case.w, &mut b).unwrap();
        prop_assume!(ra.status == Status::Solved || ra.status == Status::FastPath);
        prop_assert_eq!((rb.status, rb.stage), (Status::Solved, Stage::Margin));
        assert_meets_everything(&case.set, &case.w, &b, "max_margin");
        let loads = margin::reference_loads(&case.set, &field(&case.set, &case.w));
        let ma = margin::friction_margin(&case.set, &loads, &a.forces);
        let mb = margin::friction_margin(&case.set, &loads, &b.forces);
        prop_assert!(mb >= ma.max(0.0) - 1e-5, "margin {} below min_interaction's {}", mb, ma);
        prop_assert!(max_m.last_margin() >= -1e-6 && max_m.last_margin() <= 1.0 + 1e-6);
    }
}

/// The tripod across the slope with legs whose limits lie 15 % below the joint torques
/// of the margin answer without limits (at least 0.5 N·m): those limits bind.
fn slope_with_binding_legs() -> (ContactSet<CAP>, Wrench) {
    let (set, w) = sideways_slope(18.0, 0.45, TRIPOD);
    let free_legs = with_legs(&set, 0.6, &[Vector3::repeat(1e3); 6]);
    let mut alloc: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
    let mut out = Allocation::default();
    alloc.allocate(&free_legs, &w, &mut out).unwrap();
    let tau: Vec<Vector3<f64>> = (0..6)
        .map(|i| {
            let t = free_legs
                .get(i)
                .unwrap()
                .leg
                .unwrap()
                .jacobian
                .tr_mul(&out.forces[i])
                .abs();
            t.map(|x| (0.85 * x).max(0.5))
        })
        .collect();
    (with_legs(&set, 0.6, &tau), w)
}

/// Joint-torque limits in the margin program: on the heavy body (one leg's motors too
/// weak for its share) and on the slope (limits below what the unlimited margin answer
/// needs), max_margin answers from the margin program with the limits met, binding, the
/// wrench, cones and normal limits met, a margin no smaller than the minimum-interaction
/// answer's under the same limits, the largest margin there is (bisection with the torque
/// rows) and the forces of a fresh solve of the program written from its statement.
#[test]
fn torque_limits_bind_in_the_margin_program() {
    for (name, (set, w)) in [("heavy body", heavy_body()), ("slope", slope_with_binding_legs())] {
        let f_eq = field(&set, &w);
        let loads = margin::reference_loads(&set, &f_eq);
        let rule = loads_by_rule(&set, &f_eq);
        for (i, (l, r)) in loads.iter().zip(&rule).enumerate() {
            assert!((l - r).abs() < 1e-12, "{name}: reference load {i}: {l} vs {r}");
        }
        let mut min_int: Allocator<CAP> = Allocator::new(&config(Objective::MinInteraction, 1.0)).unwrap();
        let mut max_m: Allocator<CAP> = Allocator::new(&config(Objective::MaxMargin, 1.0)).unwrap();
        let (mut a, mut b) = (Allocation::default(), Allocation::default());
        let ra = min_int.allocate(&set, &w, &mut a).unwrap();
        let rb = max_m.allocate(&set, &w, &mut b).unwrap();
        assert_eq!(ra.status, Status::Solved, "{name}: {ra:?}");
        assert_eq!((rb.status, rb.stage), (Status::Solved, Stage::Margin), "{name}: {rb:?}");
        assert_meets_everything(&set, &w, &a, "min_interaction");
        assert_meets_everything(&set, &w, &b, "max_margin");
        let wt = worst_torque(&set, &b.forces);
        assert!(wt <= 1e-6, "{name}: a joint exceeds its limit by {wt} of it");
        assert!(rb.max_torque_violation <= 1e-6 * 30.0, "{name}: {rb:?}");
        assert!(wt > -1e-6, "{name}: a torque limit binds ({wt})");
        assert!(
            b.torque_limited.iter().any(|&t| t),
            "{name}: {:?}",
            b.torque_utilization
        );
        // Without the limits the margin answer would exceed them.
        let mut free = set;
        for i in 0..6 {
            free.set_leg(i, None).unwrap();
        }
        let mut c = Allocation::default();
        let rc = max_m.allocate(&free, &w, &mut c).unwrap();
        assert_eq!(rc.stage, Stage::Margin);
        let needed = worst_torque(&set, &c.forces);
        assert!(
            needed > 0.1,
            "{name}: the unlimited answer needs {needed} more than the limits"
        );
        let (ma, mb) = (
            margin::friction_margin(&set, &loads, &a.forces),
            margin::friction_margin(&set, &loads, &b.forces),
        );
        let mc = margin::friction_margin(&set, &loads, &c.forces);
        println!(
            "{name}: margin min_interaction {ma:.4}, max_margin {mb:.4} (without torque limits {mc:.4}); \
             torque utilisation {:.4?}",
            &b.torque_utilization[..6]
        );
        assert!(mb >= ma.max(0.0) - 1e-5, "{name}: margin {mb} vs {ma}");
        // The program from its statement with the torque rows, by a fresh solver.
        max_m.allocate(&set, &w, &mut b).unwrap();
        assert!(
            (max_m.last_margin() - mb).abs() < 1e-5,
            "{name}: {} vs {mb}",
            max_m.last_margin()
        );
        let best = largest_margin(&set, &w, &rule);
        assert!((mb - best).abs() < 2e-5, "{name}: margin {mb}, largest feasible {best}");
        let (f, m) = fresh_margin(&set, &w, 1.0);
        let d = (0..6).map(|i| (f[i] - b.forces[i]).amax()).fold(0.0, f64::max);
        assert!(d < 1e-3, "{name}: forces differ by {d} N");
        assert!(
            (m - max_m.last_margin()).abs() < 1e-5,
            "{name}: m {m} vs {}",
            max_m.last_margin()
        );
    }
}
