//! The closed form against nalgebra's SVD pseudo-inverse and Cholesky normal
//! equations, n = 3, 4, 6, 8, 16, 64, in one run. Prints a table of medians and
//! ratios at the end (from criterion's own estimates).

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion};
use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
use nalgebra::{DVector, Vector3};
use std::hint::black_box;
use std::path::PathBuf;

const SIZES: [usize; 6] = [3, 4, 6, 8, 16, 64];

/// n feet on an ellipse with some height variation, like a robot on rough ground.
fn feet(n: usize) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64 + 0.1;
            Vector3::new(0.3 * a.cos(), 0.2 * a.sin(), -0.12 + 0.02 * (3.0 * a).sin())
        })
        .collect()
}

fn wrench() -> Wrench {
    Wrench::new(Vector3::new(5.0, -3.0, 196.2), Vector3::new(1.5, -2.0, 0.4))
}

fn closed_form<const N: usize>(c: &mut Criterion, n: usize) {
    let contacts: Vec<Contact> = feet(n).into_iter().map(|p| Contact::at("f", p).unwrap()).collect();
    let set: ContactSet<N> = ContactSet::from_contacts(&contacts).unwrap();
    let w = wrench();
    let mut out: Forces<N> = [Vector3::zeros(); N];
    let mut group = c.benchmark_group("field");
    // The forces alone: centroid, (nI)⁻¹, ω, F_i, with the wrench validated.
    group.bench_with_input(BenchmarkId::new("closed_form", n), &n, |b, _| {
        b.iter(|| {
            let op = EquilibratingOperator::new(black_box(&set));
            black_box(op.forces(black_box(&w), &mut out).unwrap());
            black_box(&out);
        })
    });
    // Plus the screw axis (u, L, h, ρ) and the solvability report.
    group.bench_with_input(BenchmarkId::new("closed_form_with_screw", n), &n, |b, _| {
        b.iter(|| {
            let op = EquilibratingOperator::new(black_box(&set));
            black_box(op.field(black_box(&w), &mut out).unwrap());
        })
    });
}

fn baselines(c: &mut Criterion, n: usize) {
    let g = common::grasp(&feet(n));
    let w = wrench();
    let wv = DVector::from_iterator(6, w.force.iter().chain(w.torque.iter()).copied());
    let mut group = c.benchmark_group("field");
    group.bench_with_input(BenchmarkId::new("cholesky_normal_equations", n), &n, |b, _| {
        b.iter(|| black_box(common::min_norm_cholesky(black_box(&g), black_box(&wv))))
    });
    group.bench_with_input(BenchmarkId::new("svd_pseudo_inverse", n), &n, |b, _| {
        b.iter(|| black_box(common::min_norm_svd(black_box(&g), black_box(&wv))))
    });
}

fn out_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/criterion")
}

fn median_ns(id: &str, n: usize) -> Option<f64> {
    let p = out_dir()
        .join("field")
        .join(id)
        .join(n.to_string())
        .join("new/estimates.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn main() {
    let mut c = Criterion::default().output_directory(&out_dir()).configure_from_args();
    for n in SIZES {
        match n {
            0..=8 => closed_form::<8>(&mut c, n),
            9..=16 => closed_form::<16>(&mut c, n),
            _ => closed_form::<64>(&mut c, n),
        }
        baselines(&mut c, n);
    }
    c.final_summary();
    println!("\nmedians (ns) and ratios to the closed form");
    println!("| n | closed form | + screw axis | Cholesky normal eq. | SVD pseudo-inverse | Cholesky / closed | SVD / closed | SVD / (closed + screw) |");
    println!("|---|---|---|---|---|---|---|---|");
    for n in SIZES {
        let (Some(cf), Some(cs), Some(ch), Some(svd)) = (
            median_ns("closed_form", n),
            median_ns("closed_form_with_screw", n),
            median_ns("cholesky_normal_equations", n),
            median_ns("svd_pseudo_inverse", n),
        ) else {
            continue;
        };
        println!(
            "| {n} | {cf:.1} | {cs:.1} | {ch:.1} | {svd:.1} | {:.1}x | {:.1}x | {:.1}x |",
            ch / cf,
            svd / cf,
            svd / cs
        );
    }
}
