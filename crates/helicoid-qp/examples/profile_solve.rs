//! Repeats one stressed hexapod allocation, for profiling: `cargo run --release
//! -p helicoid-qp --example profile_solve -- [repeats]`.
#[path = "../tests/common/mod.rs"]
mod common;

use helicoid::Wrench;
use helicoid_qp::{Allocation, Allocator, AllocatorConfig};
use nalgebra::Vector3;
use std::time::Instant;

/// Repeats one stressed hexapod allocation.
#[derive(clap::Parser)]
struct Cli {
    /// Number of allocations.
    #[arg(default_value_t = 20_000)]
    repeats: usize,
}

fn main() {
    let repeats = <Cli as clap::Parser>::parse().repeats.max(1);
    let set = common::hexapod_with_mu([0.8, 0.25, 0.8, 0.8, 0.25, 0.8], 2.0);
    let w = Wrench::new(Vector3::new(20.0, 55.0, 190.0), Vector3::new(2.0, -1.0, 1.0));
    let mut alloc: Allocator = Allocator::new(&AllocatorConfig::default()).unwrap();
    let mut out = Allocation::default();
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats {
        let t = Instant::now();
        last = Some(alloc.allocate(&set, &w, &mut out).unwrap());
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(f64::total_cmp);
    println!("{:?}", last.unwrap());
    println!(
        "p50 {:.2} µs  p99 {:.2} µs",
        times[repeats / 2],
        times[repeats * 99 / 100]
    );
}
