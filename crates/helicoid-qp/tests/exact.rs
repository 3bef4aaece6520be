//! The fast exact path against Clarabel, the solver of record: every answer the
//! exact path gives agrees with Clarabel at tolerances 1e-10 (see
//! `agrees_with_clarabel`), over random stance patterns, slopes, μ per foot in
//! [0.05, 1.2], near-degenerate and near-infeasible sets; what it cannot certify
//! Clarabel answers as before.

mod common;

use common::*;
use helicoid::{ContactSet, Wrench};
use helicoid_qp::exact::{EQUILIBRIUM_TOL, KKT_TOL};
use helicoid_qp::{cone, Allocation, Allocator, Report, Stage, Status};

use clarabel::solver::{DefaultSettingsBuilder, SolverStatus};
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

/// Checks an exact-path answer against a fresh Clarabel solve of the problem
/// written from its statement (`common::fresh_solve`, tolerances 1e-10): the exact
/// answer's objective is no higher beyond 1e-9 relative, it violates no constraint,
/// meets the wrench to 1e-9 relative, and its forces agree with Clarabel's to 1e-5 N
/// or, where Clarabel's own answer is less accurate than that, to Clarabel's certified
/// accuracy √(2 gap) (a 1-strongly convex objective: ½‖F − F*‖² ≤ P(F) − P*). Being
/// the optimum it must also satisfy that inequality against Clarabel's point.
/// Clarabel's own point may be infeasible by its tolerance, so the objective
/// comparison allows Clarabel's duality gap and what its violations can gain (times
/// its multipliers) besides the 1e-9 relative.
/// Returns the force difference (N) and the objective's excess over Clarabel's
/// (relative; negative when lower).
fn agrees_with_clarabel(
    set: &ContactSet<CAP>,
    w: &Wrench,
    out: &Allocation<CAP>,
    r: &Report,
) -> Result<(f64, f64), TestCaseError> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_feas(1e-10)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .build()
        .unwrap();
    let reference = fresh_solve(set, w, settings);
    prop_assert!(
        matches!(reference.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "reference {:?}",
        reference.status
    );
    let expected = by_contact(set, &reference.x);
    let (ours, theirs) = (objective(set, w, &out.forces), objective(set, w, &expected));
    let their_violation = set
        .iter()
        .zip(&expected)
        .filter(|(c, _)| c.in_contact)
        .map(|(c, f)| cone::violation(c, f))
        .fold(0.0, f64::max);
    let their_residual = (*w - set.resultant(&expected)).max_abs();
    // Clarabel's point may leave the equality and the cones by its tolerance and gain
    // objective from it: to first order its violations times its own multipliers
    // (large near the boundary of what the stance can produce).
    let z_eq: f64 = reference.z[..6].iter().map(|z| z.abs()).sum();
    let z_ineq: f64 = reference.z[6..].iter().map(|z| z.abs()).sum();
    let slack =
        1e-9 * theirs.max(1.0) + reference.gap.max(0.0) + z_eq * their_residual + z_ineq * their_violation.max(0.0);
    prop_assert!(
        ours <= theirs + slack,
        "objective {} vs Clarabel {} (gap {:e}, its residual {:e}, violation {:e}; {:?})",
        ours,
        theirs,
        reference.gap,
        their_residual,
        their_violation,
        r
    );
    for (c, f) in set.iter().zip(&out.forces) {
        if c.in_contact {
            prop_assert!(
                cone::violation(c, f) <= KKT_TOL * f.amax().max(1.0),
                "violation {:e}",
                cone::violation(c, f)
            );
        }
    }
    let residual = (*w - set.resultant(&out.forces)).max_abs() / w.max_abs().max(1.0);
    prop_assert!(residual <= EQUILIBRIUM_TOL, "equilibrium {:e}", residual);
    prop_assert!(r.residual.max_abs() <= EQUILIBRIUM_TOL * w.max_abs().max(1.0));
    let d2: f64 = (0..CAP).map(|i| (out.forces[i] - expected[i]).norm_squared()).sum();
    // The objective is ½‖F − F_eq‖² (strongly convex, modulus 1), so a feasible point
    // whose objective is within δ of the optimum lies within √(2δ) of it. Clarabel's point
    // is within its gap in objective and off the feasible set by its tolerance: δ is the
    // `slack` above (gap, relative tolerance and violations times multipliers), not the
    // gap alone (a case whose residual-weighted term exceeded the gap failed that bound
    // while our answer's KKT residuals were all below 1e-15).
    let accuracy = (2.0 * slack).sqrt();
    prop_assert!(
        d2.sqrt() <= 1e-5f64.max(accuracy),
        "{:e} N from Clarabel, whose accuracy is {:e} N ({:?})",
        d2.sqrt(),
        accuracy,
        r
    );
    prop_assert!(
        0.5 * d2 <= (theirs - ours).max(0.0) + slack,
        "½‖ΔF‖² {:e} above the objective gap {:e}",
        0.5 * d2,
        theirs - ours
    );
    Ok((d2.sqrt(), (ours - theirs) / theirs.max(1.0)))
}

/// Legs anywhere in μ ∈ [0.05, 1.2] and slopes to 35°; with `boundary`, every force
/// of the construction sits on its cone's surface and on a normal-force limit, so the
/// demand lies on the boundary of what the stance can produce (near-infeasible).
fn leg(boundary: bool) -> impl Strategy<Value = Leg> {
    (leg_in(0.05..1.2, 0.0..1.0, 0.0..1.0), any::<bool>()).prop_map(move |((s, h, mu, fnr, ftr, phi), top)| {
        if boundary {
            (s, h, mu, if top { 1.0 } else { 0.0 }, 1.0, phi)
        } else {
            (s, h, mu, fnr, ftr, phi)
        }
    })
}

/// Random stance patterns on the hexapod, near-degenerate (lateral offsets squeezed
/// to as little as 1 %) or not, near-infeasible or not, limits [0..5, 30..150] N.
fn case() -> impl Strategy<Value = Case> {
    (
        stance(),
        any::<bool>(),
        prop::array::uniform3(-0.03..0.03f64),
        prop_oneof![Just(1.0), 0.01..1.0f64],
        0.0..5.0f64,
        30.0..150.0f64,
    )
        .prop_flat_map(|(st, boundary, jitter, squeeze, fmin, fmax)| {
            prop::collection::vec(leg(boundary), 6)
                .prop_map(move |legs| build_case(st, &legs, jitter, squeeze, fmin, fmax))
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn exact_answers_are_clarabels_optimum(case in case(), lateral in -30.0..30.0f64) {
        // The construction's demand, and one pushed sideways (it may leave what the
        // cones allow: then Clarabel must certify infeasibility, not the exact path).
        for w in [case.w, Wrench::new(case.w.force + Vector3::new(lateral, 0.0, 0.0), case.w.torque)] {
            let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
            let mut out = Allocation::default();
            let r = alloc.allocate(&case.set, &w, &mut out).unwrap();
            if r.stage == Stage::Exact {
                prop_assert_eq!(r.status, Status::Solved);
                prop_assert!(r.exact.is_some_and(|k| k.certified()));
                agrees_with_clarabel(&case.set, &w, &out, &r)?;
            } else {
                // Whatever the exact path could not certify is Clarabel's, as before.
                prop_assert!(r.exact.is_none_or(|k| !k.certified()), "{:?}", r);
                let mut reference: Allocator<CAP> = Allocator::new(&{
                    let mut c = relaxed();
                    c.exact.enabled = false;
                    c
                }).unwrap();
                let mut expected = Allocation::default();
                let rr = reference.allocate(&case.set, &w, &mut expected).unwrap();
                prop_assert_eq!((r.status, r.stage), (rr.status, rr.stage));
                prop_assert_eq!(out.forces, expected.forces);
            }
        }
    }
}

/// Samples `count` values of `strategy` with proptest's deterministic runner.
fn samples<S: Strategy>(strategy: S, count: usize) -> Vec<S::Value> {
    let mut runner = TestRunner::deterministic();
    (0..count)
        .map(|_| strategy.new_tree(&mut runner).unwrap().current())
        .collect()
}

/// The exact path must carry the solver's load, not only be correct when it speaks:
/// of the feasible instances the field cannot answer, it certifies nearly all.
#[test]
fn exact_path_answers_nearly_every_feasible_solver_tick() {
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let (mut exact, mut solver, mut close) = (0, 0, 0);
    let (mut worst_d, mut worst_excess) = (0.0f64, f64::NEG_INFINITY);
    for case in samples(feasible_case(), 300) {
        let r = alloc.allocate(&case.set, &case.w, &mut out).unwrap();
        assert!(r.status.meets_wrench(), "{r:?}");
        match r.stage {
            Stage::Exact => {
                exact += 1;
                let (d, excess) = agrees_with_clarabel(&case.set, &case.w, &out, &r).unwrap();
                close += (d <= 1e-5) as usize;
                worst_d = worst_d.max(d);
                worst_excess = worst_excess.max(excess);
            }
            Stage::Primary => solver += 1,
            _ => {}
        }
    }
    println!(
        "{exact} exact answers, {solver} Clarabel's; {close} within 1e-5 N of Clarabel, worst {worst_d:.1e} N; \
         objective at most {worst_excess:.1e} relative above Clarabel's"
    );
    assert!(
        exact >= 100,
        "{exact} exact answers: too few instances needed the solver"
    );
    assert!(
        solver * 50 <= exact,
        "Clarabel answered {solver} of {} solver ticks",
        exact + solver
    );
}

/// A wrench drifting slowly on a 20° slope with two feet on ice, tick after tick as
/// in the simulator: warm-started from the previous tick, the exact path needs at
/// at most 2 Newton steps per tick on average (3 at most), and fewer than cold.
#[test]
fn warm_start_follows_a_drifting_wrench_in_one_step() {
    let set = hexapod_with_mu([0.8, 0.25, 0.8, 0.8, 0.25, 0.8], 2.0);
    let mut warm: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let (mut warm_steps, mut cold_steps, mut ticks) = (0, 0, 0);
    let mut out = Allocation::default();
    for k in 0..400 {
        let t = k as f64 * 1e-3;
        let g = nalgebra::Rotation3::new(Vector3::x() * (20f64 + 2.0 * (3.0 * t).sin()).to_radians())
            * Vector3::new(0.0, 0.0, 196.2);
        let w = Wrench::new(
            g + Vector3::new(5.0 * (2.0 * t).sin(), 0.0, 0.0),
            Vector3::new(0.5 * t.cos(), 0.3, 0.1),
        );
        let r = warm.allocate(&set, &w, &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Exact), "tick {k}: {r:?}");
        if k % 40 == 0 {
            agrees_with_clarabel(&set, &w, &out, &r).unwrap();
        }
        let mut cold: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
        let rc = cold.allocate(&set, &w, &mut Allocation::default()).unwrap();
        if k > 0 {
            warm_steps += r.newton_steps;
            cold_steps += rc.newton_steps;
            ticks += 1;
        }
        assert!(k == 0 || r.newton_steps <= 3, "tick {k}: {} steps", r.newton_steps);
    }
    println!(
        "Newton steps per tick: warm {:.2}, cold {:.2}",
        warm_steps as f64 / ticks as f64,
        cold_steps as f64 / ticks as f64
    );
    assert!(warm_steps <= ticks * 2, "warm {warm_steps} steps over {ticks} ticks");
    assert!(
        warm_steps < cold_steps,
        "warm {warm_steps} vs cold {cold_steps} steps over {ticks} ticks"
    );
}

/// Fixtures that fail on purpose: an infeasible demand, a degenerate stance and a
/// step cap too small never produce an exact answer.
#[test]
fn what_the_exact_path_cannot_certify_goes_to_clarabel() {
    let set = hexapod_with_mu([0.6; 6], 0.0);
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    // Pulling on the ground: infeasible. The Newton iterates diverge, the certificate
    // fails on equilibrium, Clarabel certifies infeasibility and the degraded stage
    // answers.
    let pull = Wrench::new(Vector3::new(0.0, 0.0, -50.0), Vector3::new(2.0, 0.0, 0.0));
    let r = alloc.allocate(&set, &pull, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
    let k = r.exact.expect("the exact path ran");
    assert!(!k.certified() && k.equilibrium > EQUILIBRIUM_TOL, "{k:?}");

    // Two feet: rank-deficient, the exact path does not run.
    let pts = [Vector3::new(0.2, 0.0, 0.0), Vector3::new(-0.2, 0.0, 0.0)];
    let two = contacts(&pts, &[Vector3::z(); 2], &[0.6; 2], 0.0, 200.0);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 100.0), Vector3::new(3.0, 0.0, 0.0));
    let r = alloc.allocate(&two, &w, &mut out).unwrap();
    assert_eq!((r.stage, r.exact, r.newton_steps), (Stage::Degraded, None, 0), "{r:?}");

    // One Newton step from cold on a hard instance is not enough: Clarabel answers.
    let ice = hexapod_with_mu([0.8, 0.1, 0.8, 0.8, 0.1, 0.8], 2.0);
    let g = nalgebra::Rotation3::new(Vector3::y() * 22f64.to_radians()) * Vector3::new(0.0, 0.0, 196.2);
    let w = Wrench::new(g + Vector3::new(0.0, 20.0, 0.0), Vector3::new(2.0, -3.0, 1.0));
    let mut cfg = relaxed();
    cfg.exact.max_steps = 1;
    let mut capped: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let r = capped.allocate(&ice, &w, &mut out).unwrap();
    assert_eq!(
        (r.status, r.stage, r.newton_steps),
        (Status::Solved, Stage::Primary, 1),
        "{r:?}"
    );
    assert!(r.exact.is_some_and(|k| !k.certified()));
    // With its default cap the same instance is the exact path's, and agrees.
    let r = alloc.allocate(&ice, &w, &mut out).unwrap();
    assert_eq!(r.stage, Stage::Exact, "{r:?}");
    agrees_with_clarabel(&ice, &w, &out, &r).unwrap();
}
