//! The whole soak programme (25.3 s of gaits, slopes, ice, rank-deficient stances and
//! shoves beyond the cones, `common/soak_programme.rs`) replayed tick by tick at
//! 1 kHz through two node controllers on the shipped configuration: one as shipped
//! (the exact path warm-started tick after tick) and one with the exact path off
//! (Clarabel, the solver of record, at tolerances 1e-10). Every exact answer must be
//! Clarabel's optimum: the same status, forces within Clarabel's own accuracy here, and
//! an interaction norm (the objective) no higher than Clarabel's; every other tick
//! must match as well.

#[path = "common/soak_programme.rs"]
mod programme;

use helicoid_ipc::ContactState;
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::result::{Status, TickResult};

const MS: u64 = 1_000_000;

fn controller(exact: bool) -> Controller {
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    // Answers, not timing: a budget no loaded test machine can miss.
    cfg.allocator.time_budget_us = 1e6;
    cfg.allocator.exact.enabled = exact;
    if !exact {
        cfg.allocator.solver.tol_feas = 1e-10;
        cfg.allocator.solver.tol_gap_abs = 1e-10;
        cfg.allocator.solver.tol_gap_rel = 1e-10;
        cfg.allocator.solver.max_iter = 200;
    }
    Controller::new(&cfg).unwrap()
}

/// ½ Σ ‖F_int‖²: the program's objective ½‖F − F_eq‖² when the wrench is met.
fn objective(r: &TickResult) -> f64 {
    r.interaction.iter().map(|f| 0.5 * f.norm_squared()).sum()
}

#[test]
fn exact_answers_are_clarabels_over_the_whole_soak_programme() {
    let (mut ours, mut reference) = (controller(true), controller(false));
    let (mut a, mut b) = (TickResult::default(), TickResult::default());
    let mut sample = ContactState::default();
    let (mut exact, mut solved, mut worst_force, mut worst_objective) = (0u64, 0u64, 0.0f64, f64::NEG_INFINITY);
    let ticks = 25_300;
    for k in 0..ticks {
        let now = 10 * MS + k * MS;
        programme::generate(k as f64 * 1e-3, 20.0, &mut sample);
        sample.sequence = k + 1;
        sample.stamp_ns = now;
        ours.step(Some(&sample), now, 0, &mut a);
        reference.step(Some(&sample), now, 0, &mut b);
        assert_eq!(a.status, b.status, "tick {k}");
        if a.status == Status::Solved {
            solved += 1;
        }
        let d = (0..a.forces.len())
            .map(|i| (a.forces[i] - b.forces[i]).amax())
            .fold(0.0, f64::max);
        if a.exact {
            exact += 1;
            worst_force = worst_force.max(d);
            let (oa, ob) = (objective(&a), objective(&b));
            worst_objective = worst_objective.max((oa - ob) / ob.max(1.0));
            // Clarabel at 1e-10 was measured up to 3.7e-4 N from the optimum on random
            // instances (√(2 gap)); its objective up to 4e-9 relative below the exact
            // path's by leaving a cone by its tolerance.
            assert!(d <= 1e-3, "tick {k}: {d:e} N from Clarabel");
            assert!(
                oa <= ob + 1e-8 * ob.max(1.0),
                "tick {k}: objective {oa} vs Clarabel {ob}"
            );
            assert!(
                a.residual.force.amax().max(a.residual.torque.amax()) <= 1e-6,
                "tick {k}: {:?}",
                a.residual
            );
        } else if a.status != Status::Solved {
            // Fast path, degraded and the rest: the same stages ran on the same data
            // (Clarabel's tolerances differ: degraded answers agree to its accuracy).
            assert!(d <= 1e-2, "tick {k} ({:?}): {d:e} N", a.status);
        }
    }
    println!(
        "{ticks} ticks, {solved} solved, {exact} of them by the exact path; worst force difference {worst_force:.1e} N, \
         objective at most {worst_objective:.1e} relative above Clarabel's"
    );
    assert!(solved > 1000, "the programme needs the solver: {solved} solved ticks");
    assert!(
        exact * 100 >= solved * 98,
        "the exact path answered {exact} of {solved} solved ticks"
    );
}
