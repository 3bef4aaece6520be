//! Every field of many allocations, for comparing two versions of the allocator bit for
//! bit: `cargo run --release -p helicoid-qp --example allocation_digest -- [cases=2000]
//! > a.txt` on each, then `cmp a.txt b.txt`.
//!
//! Random contact sets (1 to 8 contacts, some collinear, tilted normals, swing feet,
//! joint-torque limits on a third of the feet) and wrenches (mostly near what the stance
//! can carry, a tenth as drawn and often infeasible), some asked twice, run in sequence
//! through one persistent allocator per configuration (defaults, a 6-contact build, the
//! exact path off, `max_margin`, iteration budgets that end in the fallbacks, the cones
//! off), so that the warm starts carry over as they do in the node. One line per
//! allocation: the report (its wall time zeroed) and the allocation, `Debug`-formatted
//! (shortest round-trip floats). Deterministic: the time budget is 1 s, far beyond any
//! solve here, and the other configurations' budgets are in iterations.
use helicoid::{Contact, ContactSet, Leg, Wrench};
use helicoid_qp::{Allocation, Allocator, AllocatorConfig, Objective, Report};
use nalgebra::{Matrix3, Vector3};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

const N: usize = 8;

fn case(rng: &mut Xoshiro256PlusPlus) -> (ContactSet<N>, Wrench) {
    let mut set = ContactSet::new();
    let k = match rng.random_range(0..10) {
        0 => rng.random_range(1..3),
        _ => rng.random_range(3..=N),
    };
    let collinear = rng.random_range(0..20) == 0;
    for _ in 0..k {
        let p = if collinear {
            Vector3::new(rng.random_range(-0.3..0.3), 0.0, -0.1)
        } else {
            Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.25..0.25),
                rng.random_range(-0.15..-0.05),
            )
        };
        let mut c = Contact::at("foot", p).unwrap();
        let tilt = rng.random_range(0.0..0.5f64);
        let head = rng.random_range(0.0..std::f64::consts::TAU);
        c.normal = Vector3::new(tilt.sin() * head.cos(), tilt.sin() * head.sin(), tilt.cos());
        c.mu = rng.random_range(0.1..1.2);
        c.normal_min = if rng.random_range(0..3) == 0 {
            rng.random_range(0.0..5.0)
        } else {
            0.0
        };
        c.normal_max = rng.random_range(20.0..250.0);
        c.in_contact = rng.random_range(0..6) != 0;
        let i = set.push(c).unwrap();
        if rng.random_range(0..3) == 0 {
            let j = Matrix3::from_fn(|_, _| rng.random_range(-0.2..0.2));
            let tau = Vector3::new(
                rng.random_range(2.0..30.0),
                rng.random_range(2.0..30.0),
                rng.random_range(2.0..30.0),
            );
            set.set_leg(i, Some(Leg::new(j, tau))).unwrap();
        }
    }
    let mut w = Wrench::new(
        Vector3::new(
            rng.random_range(-80.0..80.0),
            rng.random_range(-80.0..80.0),
            rng.random_range(-20.0..300.0),
        ),
        Vector3::new(
            rng.random_range(-20.0..20.0),
            rng.random_range(-20.0..20.0),
            rng.random_range(-10.0..10.0),
        ),
    );
    // Mostly a demand near what the stance can carry; a tenth as drawn (often infeasible).
    if rng.random_range(0..10) != 0 {
        let s = rng.random_range(0.0..0.4);
        w.force.x *= s;
        w.force.y *= s;
        w.force.z = w.force.z.abs().max(30.0) * 0.5;
        w.torque *= s * 0.3;
    }
    (set, w)
}

fn main() {
    let count: usize = std::env::args()
        .nth(1)
        .map_or(2000, |s| s.parse().expect("cases: a count"));
    let base = AllocatorConfig {
        time_budget_us: 1e6,
        ..AllocatorConfig::default()
    };
    let mut exact_off = base;
    exact_off.exact.enabled = false;
    let configs: Vec<(&str, AllocatorConfig, usize)> = vec![
        ("default", base, N),
        ("default6", base, 6),
        ("exact_off", exact_off, N),
        (
            "margin",
            AllocatorConfig {
                objective: Objective::MaxMargin,
                ..base
            },
            N,
        ),
        (
            "budget8",
            AllocatorConfig {
                iteration_budget: 8,
                ..base
            },
            N,
        ),
        (
            "budget30",
            AllocatorConfig {
                iteration_budget: 30,
                ..base
            },
            N,
        ),
        (
            "margin_budget6",
            AllocatorConfig {
                iteration_budget: 6,
                objective: Objective::MaxMargin,
                ..base
            },
            N,
        ),
        (
            "no_cones",
            AllocatorConfig {
                friction_cones: false,
                ..base
            },
            N,
        ),
    ];
    for (name, cfg, cap) in configs {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x5EED_0021);
        let mut alloc: Allocator<N> = Allocator::with_contacts(&cfg, cap).unwrap();
        let mut out: Allocation<N> = Allocation::default();
        for k in 0..count {
            let (set, w) = case(&mut rng);
            // Sometimes the same input twice (the repeat of an iteration budget).
            let reps = if rng.random_range(0..10) == 0 { 2 } else { 1 };
            for _ in 0..reps {
                match alloc.allocate(&set, &w, &mut out) {
                    Ok(r) => {
                        let r = Report {
                            solve_time_us: 0.0,
                            ..r
                        };
                        println!("{name} {k} {r:?} {out:?}");
                    }
                    Err(e) => println!("{name} {k} error {e:?}"),
                }
            }
        }
    }
}
