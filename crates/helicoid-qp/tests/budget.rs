//! The budget in interior-point iterations (answers that no clock decides) and the
//! warm fallback after a budget runs out.

mod common;

use common::*;
use helicoid::{ContactSet, EquilibratingOperator, Forces, Wrench};
use helicoid_qp::{cone, fallback, Allocation, Allocator, AllocatorConfig, Fallback, Report, Stage, Status};
use nalgebra::Vector3;
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;

/// A fixed sequence of random feasible hexapod cases (slopes, friction, stances),
/// each also with a stronger demand that may leave the cones.
fn cases(count: usize) -> Vec<Case> {
    let mut runner = TestRunner::deterministic();
    let mut out = Vec::new();
    for k in 0..count {
        let mut c = stressed().new_tree(&mut runner).unwrap().current();
        if k % 3 == 2 {
            c.w.force.x += 40.0;
            c.w.torque.z += 5.0;
        }
        out.push(c);
    }
    out
}

/// Feasible cases with every foot's force at 70-100 % of its cone radius: the field
/// mostly leaves a cone.
fn stressed() -> impl Strategy<Value = Case> {
    (
        stance(),
        proptest::collection::vec(leg_in(0.3..0.8, 0.05..0.95, 0.7..1.0), 6),
        proptest::array::uniform3(-0.03..0.03f64),
    )
        .prop_map(|(st, legs, jitter)| build_case(st, &legs, jitter, 1.0, 2.0, 150.0))
}

fn run(cfg: &AllocatorConfig, cases: &[Case]) -> Vec<(Forces<CAP>, Report)> {
    let mut alloc: Allocator<CAP> = Allocator::new(cfg).unwrap();
    let mut out = Allocation::default();
    cases
        .iter()
        .map(|c| {
            let r = alloc.allocate(&c.set, &c.w, &mut out).unwrap();
            (out.forces, r)
        })
        .collect()
}

fn bits(f: &Forces<CAP>) -> Vec<u64> {
    f.iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect()
}

fn budget(iterations: u32) -> AllocatorConfig {
    let mut c = AllocatorConfig {
        iteration_budget: iterations,
        // A time budget no allocation could meet: it must not be read.
        time_budget_us: 10.0,
        ..AllocatorConfig::default()
    };
    c.solver.max_iter = 100;
    c
}

#[test]
fn an_iteration_budget_gives_identical_answers_run_after_run() {
    let cases = cases(150);
    for (iterations, exact) in [(2, false), (5, true), (100, false)] {
        let mut cfg = budget(iterations);
        cfg.exact.enabled = exact;
        let first = run(&cfg, &cases);
        let second = run(&cfg, &cases);
        for (k, (a, b)) in first.iter().zip(&second).enumerate() {
            assert_eq!(
                bits(&a.0),
                bits(&b.0),
                "budget {iterations}, case {k}: {:?} / {:?}",
                a.1,
                b.1
            );
            assert_eq!(
                (a.1.status, a.1.stage, a.1.iterations),
                (b.1.status, b.1.stage, b.1.iterations)
            );
            assert!(a.1.iterations <= iterations, "case {k}: {:?}", a.1);
            assert!(
                a.1.max_violation <= helicoid_qp::CLIP_TOL * 150.0,
                "case {k}: {:?}",
                a.1
            );
        }
        let timeouts = first.iter().filter(|r| r.1.status == Status::Timeout).count();
        let solver = first.iter().filter(|r| r.1.iterations > 0).count();
        assert!(
            solver > if exact { 5 } else { 20 },
            "budget {iterations}: only {solver} solver ticks"
        );
        if iterations == 2 {
            assert!(timeouts > 10, "budget {iterations}: only {timeouts} timeouts");
        } else {
            assert!(iterations == 5 || timeouts == 0, "a generous budget ran out");
        }
    }
}

#[test]
fn a_generous_iteration_budget_matches_a_generous_time_budget() {
    let cases = cases(150);
    let mut timed = AllocatorConfig {
        time_budget_us: 1e6,
        ..budget(0)
    };
    timed.exact.enabled = false;
    let mut counted = budget(200);
    counted.exact.enabled = false;
    let timed = run(&timed, &cases);
    let counted = run(&counted, &cases);
    let mut clarabel = 0;
    for (k, (t, c)) in timed.iter().zip(&counted).enumerate() {
        assert_eq!(bits(&t.0), bits(&c.0), "case {k}: {:?} / {:?}", t.1, c.1);
        assert_eq!((t.1.status, t.1.stage), (c.1.status, c.1.stage), "case {k}");
        clarabel += (t.1.iterations > 0) as usize;
    }
    assert!(clarabel > 10, "only {clarabel} Clarabel solves compared");
}

#[test]
fn an_exhausted_iteration_budget_is_a_timeout_after_exactly_that_many_iterations() {
    let set = hexapod_with_mu([0.8, 0.15, 0.8, 0.8, 0.15, 0.8], 2.0);
    let w = Wrench::new(Vector3::new(0.0, 50.0, 196.2), Vector3::zeros());
    let mut cfg = budget(4);
    cfg.exact.enabled = false;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let r = alloc.allocate(&set, &w, &mut Allocation::default()).unwrap();
    assert_eq!(
        (r.status, r.stage, r.iterations),
        (Status::Timeout, Stage::Fallback, 4),
        "{r:?}"
    );
    // An infeasible demand: the degraded stage gets what the primary stage left.
    let huge = Wrench::new(Vector3::new(0.0, 0.0, 5000.0), Vector3::zeros());
    for iterations in [4, 30] {
        cfg.iteration_budget = iterations;
        alloc.update_config(&cfg).unwrap();
        let r = alloc.allocate(&set, &huge, &mut Allocation::default()).unwrap();
        assert!(r.iterations <= iterations, "{r:?}");
        if iterations == 30 {
            assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
        } else {
            assert_eq!(r.status, Status::Timeout, "{r:?}");
        }
    }
}

/// |w − G F| (Euclidean over the six components) and the weighted error of `cfg`.
fn given_up(set: &ContactSet<CAP>, w: &Wrench, f: &Forces<CAP>) -> f64 {
    let r = *w - EquilibratingOperator::new(set).resultant(f);
    (r.force.norm_squared() + r.torque.norm_squared()).sqrt()
}

/// The cold fallback computed here from its definition.
fn cold(set: &ContactSet<CAP>, w: &Wrench) -> Forces<CAP> {
    let mut f = [Vector3::zeros(); CAP];
    EquilibratingOperator::new(set).field(w, &mut f).unwrap();
    for (i, c) in set.iter().enumerate() {
        f[i] = if c.in_contact {
            cone::clip(c, &f[i])
        } else {
            Vector3::zeros()
        };
    }
    f
}

fn assert_inside(set: &ContactSet<CAP>, f: &Forces<CAP>) {
    for (i, c) in set.iter().enumerate() {
        if c.in_contact {
            assert!(cone::violation(c, &f[i]) <= 1e-9, "foot {i}: {:?}", f[i]);
        } else {
            assert_eq!(f[i], Vector3::zeros(), "swing foot {i}");
        }
    }
}

/// The interaction forces of a generous solve of `w` on `set`.
fn solved_interaction(set: &ContactSet<CAP>, w: &Wrench) -> Forces<CAP> {
    let mut cfg = budget(200);
    cfg.exact.enabled = false;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(set, w, &mut out).unwrap();
    assert_eq!(r.status, Status::Solved, "{r:?}");
    assert!(
        out.interaction.iter().any(|v| v.norm() > 1.0),
        "the answer needs interaction"
    );
    out.interaction
}

/// The fallback the allocator would give on `now` after `previous` interaction forces.
fn fallback_on(set: &ContactSet<CAP>, w: &Wrench, previous: &Forces<CAP>) -> (Forces<CAP>, Fallback) {
    let op = EquilibratingOperator::new(set);
    let mut f_eq = [Vector3::zeros(); CAP];
    op.field(w, &mut f_eq).unwrap();
    let (f, kind) = fallback::choose(
        set,
        &op,
        w,
        &f_eq,
        previous,
        &AllocatorConfig::default().priorities.weights(),
    );
    assert_inside(set, &f);
    (f, kind)
}

const ICE: [f64; 6] = [0.8, 0.15, 0.8, 0.8, 0.15, 0.8];

#[test]
fn the_warm_fallback_wins_when_the_demand_barely_moved() {
    let ice = hexapod_with_mu(ICE, 2.0);
    let push = Wrench::new(Vector3::new(0.0, 50.0, 196.2), Vector3::zeros());
    let next = Wrench::new(Vector3::new(0.0, 51.0, 196.2), Vector3::new(0.2, 0.0, 0.0));
    let (f, kind) = fallback_on(&ice, &next, &solved_interaction(&ice, &push));
    assert_eq!(kind, Fallback::Warm);
    let warm = given_up(&ice, &next, &f);
    let cold = given_up(&ice, &next, &cold(&ice, &next));
    assert!(warm < 0.2 * cold, "warm gave up {warm}, cold {cold}");
}

#[test]
fn the_cold_fallback_wins_when_the_carried_forces_work_against_the_demand() {
    // The previous interaction reversed (still zero net wrench): it pulls the ice
    // feet further out of their cones.
    let ice = hexapod_with_mu(ICE, 2.0);
    let push = Wrench::new(Vector3::new(0.0, 50.0, 196.2), Vector3::zeros());
    let against = solved_interaction(&ice, &push).map(|v| -v);
    let (f, kind) = fallback_on(&ice, &push, &against);
    assert_eq!(kind, Fallback::Cold);
    assert_eq!(bits(&f), bits(&cold(&ice, &push)));
    // The warm candidate existed and was worse.
    let op = EquilibratingOperator::new(&ice);
    let mut f_eq = [Vector3::zeros(); CAP];
    op.field(&push, &mut f_eq).unwrap();
    let warm = fallback::warm(&ice, &op, &f_eq, &against).unwrap();
    assert_inside(&ice, &warm);
    assert!(given_up(&ice, &push, &warm) > given_up(&ice, &push, &f));
}

#[test]
fn a_foot_that_lifts_carries_nothing_and_the_rest_stays_balanced() {
    let ice = hexapod_with_mu(ICE, 2.0);
    let push = Wrench::new(Vector3::new(0.0, 50.0, 196.2), Vector3::zeros());
    let previous = solved_interaction(&ice, &push);
    let mut lifted = ice;
    lifted.set_stance(1, false).unwrap();
    let op = EquilibratingOperator::new(&lifted);
    let carried = fallback::carried(&lifted, &op, &previous).unwrap();
    assert_eq!(carried[1], Vector3::zeros());
    let r = op.resultant(&carried);
    assert!(r.max_abs() < 1e-9, "the carried forces add a wrench: {r:?}");
    let (f, kind) = fallback_on(&lifted, &push, &previous);
    assert_eq!(f[1], Vector3::zeros());
    let cold_f = cold(&lifted, &push);
    assert!(
        given_up(&lifted, &push, &f) <= given_up(&lifted, &push, &cold_f),
        "{kind:?}"
    );
    // Through the allocator: a budget of one iteration after the solved tick.
    let mut cfg = budget(1);
    cfg.exact.enabled = false;
    let mut alloc: Allocator<CAP> = Allocator::new(&AllocatorConfig {
        iteration_budget: 200,
        ..cfg
    })
    .unwrap();
    let mut out = Allocation::default();
    alloc.allocate(&ice, &push, &mut out).unwrap();
    alloc.update_config(&cfg).unwrap();
    let r = alloc.allocate(&lifted, &push, &mut out).unwrap();
    assert_eq!(
        (r.status, r.stage, r.iterations),
        (Status::Timeout, Stage::Fallback, 1),
        "{r:?}"
    );
    assert!(r.max_violation <= 1e-6, "{r:?}");
    assert_eq!(out.forces[1], Vector3::zeros());
    if r.fallback != Some(Fallback::Iterate) {
        assert_eq!((bits(&out.forces), r.fallback), (bits(&f), Some(kind)));
    }
}

#[test]
fn asking_again_for_the_same_input_changes_nothing_that_follows() {
    // A lockstep caller may send one state twice (a re-sent sample): with an iteration
    // budget the answers that follow are those of a caller who sent it once.
    let cases = cases(120);
    for (iterations, exact) in [(2, false), (5, true)] {
        let mut cfg = budget(iterations);
        cfg.exact.enabled = exact;
        let once = run(&cfg, &cases);
        let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
        let mut out = Allocation::default();
        for (k, c) in cases.iter().enumerate() {
            let repeats = 1 + k % 3;
            for _ in 0..repeats {
                let r = alloc.allocate(&c.set, &c.w, &mut out).unwrap();
                assert_eq!(
                    bits(&out.forces),
                    bits(&once[k].0),
                    "budget {iterations}, case {k}: {r:?}"
                );
                assert_eq!((r.status, r.iterations), (once[k].1.status, once[k].1.iterations));
            }
        }
    }
}
