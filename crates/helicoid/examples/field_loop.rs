//! Runs the closed form in a loop (for instruction counts under callgrind):
//! `cargo run --release -p helicoid --example field_loop -- 100000`.
use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
use nalgebra::Vector3;
use std::hint::black_box;

/// Runs the closed form in a loop.
#[derive(clap::Parser)]
struct Cli {
    /// Number of calls.
    #[arg(default_value_t = 100_000)]
    calls: usize,
}

fn main() {
    let n = <Cli as clap::Parser>::parse().calls.max(1);
    let feet = [
        [0.25, 0.15, -0.12],
        [0.0, 0.2, -0.1],
        [-0.25, 0.15, -0.12],
        [0.25, -0.15, -0.11],
        [0.0, -0.2, -0.12],
        [-0.25, -0.15, -0.12],
    ];
    let mut set: ContactSet = ContactSet::new();
    for p in feet {
        set.push(Contact::at("f", Vector3::from(p)).unwrap()).unwrap();
    }
    let w = Wrench::new(Vector3::new(5.0, -3.0, 196.2), Vector3::new(1.5, -2.0, 0.4));
    let mut f: Forces = [Vector3::zeros(); 8];
    let t = std::time::Instant::now();
    for _ in 0..n {
        let op = EquilibratingOperator::new(black_box(&set));
        black_box(op.forces(black_box(&w), &mut f).unwrap());
        black_box(&f);
    }
    println!("{:.1} ns per call", t.elapsed().as_secs_f64() * 1e9 / n as f64);
}
