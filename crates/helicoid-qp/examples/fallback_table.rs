//! The warm and the cold fallback compared on the timeout ticks of an allocator with a
//! tiny iteration budget: `cargo run --release -p helicoid-qp --example fallback_table
//! -- [iteration_budget=2] [episodes=300] [ticks=40] [exact=1] [feasible_only=0]`
//! (feasible_only=1 measures only the ticks whose demand the cones can meet).
//!
//! Each episode is a random hexapod case near its cones' edges (slopes up to 35°, μ in
//! [0.3, 0.8], forces at 70-100 % of the cone radius, random stance) whose demand then
//! drifts tick by tick (a random walk of ±0.5 N and ±0.05 N·m per tick), with one stance
//! foot lifting halfway. On every tick the budgeted allocator reports `timeout`, both fallbacks are computed from the previous
//! tick's interaction forces (the allocator's own functions, [`helicoid_qp::fallback`])
//! and measured: the wrench given up |w − G F| (the six components, N and N·m) and the
//! distance ‖F − F*‖ to the optimum F* of a generous Clarabel solve (tolerances 1e-10).
//! Deterministic: the budget is in iterations and the cases come from a fixed seed.
#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/common/quantiles.rs"]
mod quantiles;

use common::*;
use helicoid::{EquilibratingOperator, Forces, Wrench};
use helicoid_qp::{fallback, Allocation, Allocator, Fallback, Status};
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

/// Positional, as in the command above.
#[derive(clap::Parser)]
struct Args {
    /// Interior-point iterations per allocation.
    #[arg(default_value_t = 2)]
    iteration_budget: u32,
    /// Random cases.
    #[arg(default_value_t = 300)]
    episodes: usize,
    /// Ticks per case (the demand drifts from tick to tick).
    #[arg(default_value_t = 40)]
    ticks: usize,
    /// 1: the exact path on, 0: off.
    #[arg(default_value_t = 1)]
    exact: u8,
    /// 1: only the ticks whose demand the cones can meet.
    #[arg(default_value_t = 0)]
    feasible_only: u8,
}

fn norm6(r: &Wrench) -> f64 {
    (r.force.norm_squared() + r.torque.norm_squared()).sqrt()
}

fn distance(a: &Forces<CAP>, b: &Forces<CAP>) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).norm_squared()).sum::<f64>().sqrt()
}

fn main() {
    let args = <Args as clap::Parser>::parse();
    let (budget, episodes, ticks) = (args.iteration_budget, args.episodes, args.ticks);
    let (exact, feasible_only) = (args.exact != 0, args.feasible_only != 0);
    let mut cfg = relaxed();
    cfg.iteration_budget = budget;
    cfg.exact.enabled = exact;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut reference: Allocator<CAP> = Allocator::new(&tight_clarabel()).unwrap();
    let mut out = Allocation::default();
    let mut best = Allocation::default();
    let strategy = (
        stance(),
        prop::collection::vec(leg_in(0.3..0.8, 0.05..0.95, 0.7..1.0), 6),
        prop::array::uniform3(-0.03..0.03f64),
    )
        .prop_map(|(st, legs, jitter)| build_case(st, &legs, jitter, 1.0, 2.0, 150.0));
    let mut runner = TestRunner::deterministic();
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(0x9E37_79B9_7F4A_7C15);
    let mut rand = move || rand::RngExt::random_range(&mut rng, -1.0..1.0);
    let (mut total, mut timeouts) = (0usize, 0usize);
    let mut chosen = [0usize; 3];
    let (mut cold_gap, mut warm_gap, mut cold_dist, mut warm_dist) = (vec![], vec![], vec![], vec![]);
    let mut warm_wins = vec![];
    let mut optimum_gap = vec![];
    let weights = cfg.priorities.weights();
    for _ in 0..episodes {
        let mut case = strategy.new_tree(&mut runner).unwrap().current();
        let mut w = case.w;
        for t in 0..ticks {
            if t == ticks / 2 && case.set.iter().filter(|c| c.in_contact).count() > 3 {
                let i = case.set.iter().position(|c| c.in_contact).unwrap();
                case.set.set_stance(i, false).unwrap();
            }
            w.force += Vector3::new(rand(), rand(), rand()) * 0.5;
            w.torque += Vector3::new(rand(), rand(), rand()) * 0.05;
            let previous = out.interaction;
            let r = alloc.allocate(&case.set, &w, &mut out).unwrap();
            total += 1;
            if r.status != Status::Timeout {
                continue;
            }
            timeouts += 1;
            chosen[r.fallback.unwrap_or(Fallback::Cold).index()] += 1;
            let op = EquilibratingOperator::new(&case.set);
            let mut f_eq = [Vector3::zeros(); CAP];
            op.field(&w, &mut f_eq).unwrap();
            let cold = fallback::cold(&case.set, &f_eq);
            let warm = fallback::warm(&case.set, &op, &f_eq, &previous).unwrap_or(cold);
            let rr = reference.allocate(&case.set, &w, &mut best).unwrap();
            if feasible_only && rr.status != Status::Solved {
                continue;
            }
            let gap = |f: &Forces<CAP>| norm6(&(w - op.resultant(f)));
            cold_gap.push(gap(&cold));
            warm_gap.push(gap(&warm));
            cold_dist.push(distance(&cold, &best.forces));
            optimum_gap.push(gap(&best.forces));
            warm_dist.push(distance(&warm, &best.forces));
            let err = |f: &Forces<CAP>| fallback::weighted_error(&weights, &(w - op.resultant(f)));
            warm_wins.push(err(&warm) < err(&cold));
        }
    }
    println!(
        "iteration budget {budget}, exact path {}: {total} ticks, {timeouts} timeouts (answered by: iterate {}, warm {}, cold {})",
        if exact { "on" } else { "off" },
        chosen[0],
        chosen[1],
        chosen[2]
    );
    let warm_better = warm_wins.iter().filter(|b| **b).count();
    println!(
        "{}",
        if feasible_only {
            "feasible demands only"
        } else {
            "all demands"
        }
    );
    println!(
        "on every timeout tick, both fallbacks computed (warm better by the weighted wrench error on {warm_better}):"
    );
    println!("| fallback | given up median | p99 | max | to optimum median | p99 | max |");
    println!("|---|---|---|---|---|---|---|");
    for (name, g, d) in [("cold", &cold_gap, &cold_dist), ("warm", &warm_gap, &warm_dist)] {
        let (g50, g99, gmax) = quantiles::stats(g.clone());
        let (d50, d99, dmax) = quantiles::stats(d.clone());
        println!("| {name} | {g50:.3} | {g99:.3} | {gmax:.3} | {d50:.3} | {d99:.3} | {dmax:.3} |");
    }
    let (g50, g99, gmax) = quantiles::stats(optimum_gap);
    println!("| (the optimum itself) | {g50:.3} | {g99:.3} | {gmax:.3} | 0 | 0 | 0 |");
    let (mut kg, mut kd) = (vec![], vec![]);
    for k in 0..cold_gap.len() {
        // The allocator's rule: the weighted wrench error decides.
        let warm_wins = warm_wins[k];
        kg.push(if warm_wins { warm_gap[k] } else { cold_gap[k] });
        kd.push(if warm_wins { warm_dist[k] } else { cold_dist[k] });
    }
    let (g50, g99, gmax) = quantiles::stats(kg);
    let (d50, d99, dmax) = quantiles::stats(kd);
    println!("| better of the two | {g50:.3} | {g99:.3} | {gmax:.3} | {d50:.3} | {d99:.3} | {dmax:.3} |");
}
