//! The warm and the cold fallback compared on the soak programme's timeout ticks:
//! `cargo run --release -p helicoid-node --example fallback_soak -- [iteration_budget=3]
//! [cycles=1] [exact=1] [only_clipped=0]` (only_clipped=1: measure only the ticks the
//! warm or cold fallback answered, not those the solver's last iterate answered).
//!
//! The soak programme (`tests/common/soak_programme.rs`: 25.3 s of gaits, slopes, ice,
//! rank-deficient stances and shoves beyond the cones) is replayed tick by tick at 1 kHz
//! through a node controller on the shipped configuration with a tiny budget in
//! interior-point iterations (deterministic: no clock decides), and through a reference
//! controller (Clarabel alone, tolerances 1e-10, no budget that could run out). On every
//! tick the budgeted controller reports `timeout`, both fallbacks are rebuilt from what
//! the controller answered (the contacts it used and the previous tick's interaction
//! forces) with the allocator's own functions ([`helicoid_qp::fallback`]) and measured:
//! the wrench given up |w − G F| (the six components, N and N·m) and the distance
//! ‖F − F*‖ to the reference optimum F*. Prints a markdown table.

#[path = "../tests/common/soak_programme.rs"]
mod programme;
#[path = "../../helicoid-qp/tests/common/quantiles.rs"]
mod quantiles;

use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
use helicoid_ipc::ContactState;
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::result::{Status, TickResult, MAX_CONTACTS};
use helicoid_qp::fallback;
use nalgebra::Vector3;

const MS: u64 = 1_000_000;

/// Positional, as in the command above.
#[derive(clap::Parser)]
struct Args {
    /// Interior-point iterations per allocation.
    #[arg(default_value_t = 3)]
    iteration_budget: u32,
    /// Times the programme is replayed.
    #[arg(default_value_t = 1)]
    cycles: u64,
    /// 1: the exact path on, 0: off.
    #[arg(default_value_t = 1)]
    exact: u8,
    /// 1: only the ticks the warm or cold fallback answered.
    #[arg(default_value_t = 0)]
    only_clipped: u8,
}

/// The contacts a tick's answer was computed for (usable μ as μ with safety 1).
fn contacts_of(r: &TickResult, cfg: &NodeConfig) -> ContactSet<MAX_CONTACTS> {
    let live = cfg.live().expect("valid configuration");
    let mut set = ContactSet::new();
    for i in 0..r.contact_count {
        let leg = live.legs[i];
        let mut c = Contact::at("foot", r.positions[i]).expect("finite");
        c.normal = r.normals[i];
        c.mu = r.usable_mu[i];
        c.friction_safety = 1.0;
        c.normal_min = leg.normal_min;
        c.normal_max = leg.normal_max;
        c.in_contact = r.in_contact[i];
        set.push(c).expect("valid contact");
    }
    set
}

fn main() {
    let args = <Args as clap::Parser>::parse();
    let (budget, cycles) = (args.iteration_budget, args.cycles);
    let (exact, only_clipped) = (args.exact != 0, args.only_clipped != 0);
    let mut phases = std::collections::BTreeMap::new();
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    cfg.allocator.iteration_budget = budget;
    cfg.allocator.exact.enabled = exact;
    let mut reference_cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    reference_cfg.allocator.time_budget_us = 1e6;
    reference_cfg.allocator.exact.enabled = false;
    reference_cfg.allocator.solver.tol_feas = 1e-10;
    reference_cfg.allocator.solver.tol_gap_abs = 1e-10;
    reference_cfg.allocator.solver.tol_gap_rel = 1e-10;
    reference_cfg.allocator.solver.max_iter = 200;
    let mut ours = Controller::new(&cfg).unwrap();
    let mut reference = Controller::new(&reference_cfg).unwrap();
    let weights = cfg.allocator.priorities.weights();
    let (mut a, mut b) = (TickResult::default(), TickResult::default());
    let mut previous: Forces<MAX_CONTACTS> = [Vector3::zeros(); MAX_CONTACTS];
    let mut sample = ContactState::default();
    let ticks = 25_300 * cycles;
    let (mut timeouts, mut warm_chosen, mut same) = (0usize, 0usize, 0usize);
    let (mut gaps, mut dists) = ([vec![], vec![], vec![], vec![]], [vec![], vec![], vec![], vec![]]);
    for k in 0..ticks {
        let now = 10 * MS + k * MS;
        let shape = programme::generate((k % 25_300) as f64 * 1e-3, 20.0, &mut sample);
        sample.sequence = k + 1;
        sample.stamp_ns = now;
        ours.step(Some(&sample), now, 0, &mut a);
        if a.status == Status::Timeout {
            // Clarabel starts cold every solve: the reference needs no history.
            reference.step(Some(&sample), now, 0, &mut b);
            timeouts += 1;
            let set = contacts_of(&a, &cfg);
            let w = Wrench::new(Vector3::from(sample.wrench_force), Vector3::from(sample.wrench_torque));
            let op = EquilibratingOperator::new(&set);
            let mut f_eq = [Vector3::zeros(); MAX_CONTACTS];
            op.field(&w, &mut f_eq).unwrap();
            let cold = fallback::cold(&set, &f_eq);
            let warm = fallback::warm(&set, &op, &f_eq, &previous).unwrap_or(cold);
            let (kept, kind) = fallback::choose(&set, &op, &w, &f_eq, &previous, &weights);
            warm_chosen += (kind == helicoid_qp::Fallback::Warm) as usize;
            // The controller answered one of these, or the solver's iterate.
            let clipped = a.forces == kept;
            same += clipped as usize;
            *phases.entry(shape.phase).or_insert(0) += 1;
            for (j, f) in [cold, warm, kept, b.forces].iter().enumerate() {
                if only_clipped && !clipped {
                    break;
                }
                let r = w - op.resultant(f);
                gaps[j].push((r.force.norm_squared() + r.torque.norm_squared()).sqrt());
                dists[j].push(
                    f.iter()
                        .zip(&b.forces)
                        .map(|(x, y)| (x - y).norm_squared())
                        .sum::<f64>()
                        .sqrt(),
                );
            }
        }
        previous = a.interaction;
    }
    println!(
        "soak programme, {ticks} ticks, iteration budget {budget}, exact path {}: {timeouts} timeouts; \
         the controller's answer was the chosen fallback on {same} (else the solver's iterate); warm chosen on {warm_chosen}",
        if exact { "on" } else { "off" }
    );
    println!("timeouts by phase: {phases:?}; measured: {} ticks", gaps[0].len());
    println!("| fallback | given up median | p99 | max | to optimum median | p99 | max |");
    println!("|---|---|---|---|---|---|---|");
    for (j, name) in ["cold", "warm", "kept (better of the two)", "(the optimum itself)"]
        .iter()
        .enumerate()
    {
        let (g50, g99, gmax) = quantiles::stats(gaps[j].clone());
        let (d50, d99, dmax) = quantiles::stats(dists[j].clone());
        println!("| {name} | {g50:.3} | {g99:.3} | {gmax:.3} | {d50:.3} | {d99:.3} | {dmax:.3} |");
    }
}
