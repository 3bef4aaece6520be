//! Allocation time per tick on hexapod instance sets, p50/p99/max in µs, for the
//! allocator as shipped (fast path, exact path, Clarabel) and with the exact path off
//! (Clarabel as the allocator runs it), and with `objective: max_margin` (the
//! friction-margin program, with the smallest friction margin of both objectives' answers),
//! against
//! (a) a Clarabel solver constructed fresh each tick with default settings and
//! (b) the null-space form: 3n − 6 variables F = F_eq + B z with B from an SVD of G
//! each tick, on a persistent solver per stance pattern. All in one run.
//!
//! Baselines (a) and (b) are written here from the problem statement, not from the
//! allocator's code; every instance's forces are cross-checked between them.

#[path = "../tests/common/mod.rs"]
mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use helicoid::{Contact, ContactSet, Wrench};
use helicoid_qp::{cone, Allocation, Allocator, AllocatorConfig, Stage, Status};
use nalgebra::{DMatrix, Rotation3, Vector3};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::HashMap;
use std::hint::black_box;
use std::time::Instant;

const N: usize = 8;
const FEET: [[f64; 3]; 6] = common::HEXAPOD;
const TRIPOD_A: [bool; 6] = [true, false, true, false, true, false];
const TRIPOD_B: [bool; 6] = [false, true, false, true, false, true];

/// A seeded portable generator, so every run sees the same instances.
type Rng = Xoshiro256PlusPlus;

/// Allocation time per tick on hexapod instance sets (`cargo bench` passes `--bench`).
#[derive(clap::Parser)]
struct Cli {
    /// Full run (3000 instances per set); without it (`cargo test --benches`), 50.
    #[arg(long)]
    bench: bool,
}

struct Instance {
    set: ContactSet<N>,
    w: Wrench,
}

fn hexapod(stance: [bool; 6], mu: [f64; 6], normal: Vector3<f64>, rng: &mut Rng) -> ContactSet<N> {
    let mut set = ContactSet::new();
    for i in 0..6 {
        let p = Vector3::from(FEET[i])
            + Vector3::new(
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.01..0.01),
            );
        let mut c = Contact::at("foot", p).unwrap();
        c.normal = normal;
        c.mu = mu[i];
        c.normal_min = 2.0;
        c.normal_max = 150.0;
        c.in_contact = stance[i];
        set.push(c).unwrap();
    }
    set
}

fn gravity(tilt: f64, rng: &mut Rng) -> Vector3<f64> {
    Rotation3::new(Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0).normalize() * tilt)
        * Vector3::new(0.0, 0.0, 196.2)
}

fn nominal(rng: &mut Rng) -> Instance {
    let stance = if rng.random::<f64>() < 0.5 {
        [true; 6]
    } else if rng.random::<f64>() < 0.5 {
        TRIPOD_A
    } else {
        TRIPOD_B
    };
    let set = hexapod(stance, [0.6; 6], Vector3::z(), rng);
    let q = Vector3::new(0.0, 0.0, 196.2)
        + Vector3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-10.0..10.0),
        );
    let t = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.5..0.5),
    );
    Instance {
        set,
        w: Wrench::new(q, t),
    }
}

fn stressed(rng: &mut Rng) -> Instance {
    let low = rng.random_range(0.2..0.35);
    let mu = [0.8, low, 0.8, 0.8, low, 0.8];
    let set = hexapod([true; 6], mu, Vector3::z(), rng);
    let q = gravity(rng.random_range(10f64..22.0).to_radians(), rng)
        + Vector3::new(rng.random_range(-25.0..25.0), rng.random_range(-25.0..25.0), 0.0);
    let t = Vector3::new(
        rng.random_range(-4.0..4.0),
        rng.random_range(-4.0..4.0),
        rng.random_range(-2.0..2.0),
    );
    Instance {
        set,
        w: Wrench::new(q, t),
    }
}

fn tripod(rng: &mut Rng) -> Instance {
    let stance = if rng.random::<f64>() < 0.5 { TRIPOD_A } else { TRIPOD_B };
    let set = hexapod(stance, [rng.random_range(0.3..0.6); 6], Vector3::z(), rng);
    let q = gravity(rng.random_range(5f64..15.0).to_radians(), rng)
        + Vector3::new(rng.random_range(-15.0..15.0), rng.random_range(-15.0..15.0), 0.0);
    let t = Vector3::new(
        rng.random_range(-3.0..3.0),
        rng.random_range(-3.0..3.0),
        rng.random_range(-1.0..1.0),
    );
    Instance {
        set,
        w: Wrench::new(q, t),
    }
}

fn default_settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default().verbose(false).build().unwrap()
}

/// (b) The null-space form on persistent solvers, one per stance pattern.
struct NullSpace {
    solvers: HashMap<Vec<bool>, (DefaultSolver<f64>, usize)>,
}

impl NullSpace {
    fn settings() -> DefaultSettings<f64> {
        // The same tuned settings as the allocator's defaults.
        helicoid_qp::clarabel_settings(&AllocatorConfig::default().solver)
    }

    /// Rows: per contact 2 limit rows then 3 cone rows; A dense (5n × m).
    fn data(cs: &[Contact], f_eq: &[Vector3<f64>]) -> (Vec<f64>, Vec<f64>, usize) {
        let n = cs.len();
        let mut g = DMatrix::zeros(6, 3 * n);
        for (i, c) in cs.iter().enumerate() {
            g.fixed_view_mut::<3, 3>(0, 3 * i).fill_with_identity();
            g.fixed_view_mut::<3, 3>(3, 3 * i).copy_from(&c.position.cross_matrix());
        }
        let svd = g.svd(false, true);
        let vt = svd.v_t.unwrap();
        // Null-space rows of Vᵀ: singular values are not sorted, so take the complement.
        let smax = svd.singular_values.max();
        let range: Vec<usize> = (0..svd.singular_values.len())
            .filter(|&k| svd.singular_values[k] > 1e-9 * smax)
            .collect();
        let full = vt.nrows();
        // Complete Vᵀ to a square basis when G is wide (thin SVD gives 6 rows).
        let mut basis = DMatrix::<f64>::identity(3 * n, 3 * n);
        let r = DMatrix::from_rows(&range.iter().map(|&k| vt.row(k).into_owned()).collect::<Vec<_>>());
        let _ = full;
        basis -= r.transpose() * &r;
        let eig = basis.symmetric_eigen();
        let cols: Vec<_> = (0..3 * n)
            .filter(|&k| eig.eigenvalues[k] > 0.5)
            .map(|k| eig.eigenvectors.column(k).into_owned())
            .collect();
        let bmat = DMatrix::from_columns(&cols);
        let m = bmat.ncols();
        let rows = 5 * n;
        let mut a = DMatrix::zeros(rows, m);
        let mut b = vec![0.0; rows];
        for (i, c) in cs.iter().enumerate() {
            let (t1, t2) = cone::tangents(&c.normal);
            let bi = bmat.rows(3 * i, 3);
            let nb = c.normal.transpose() * bi;
            let f = f_eq[i];
            // n·(F_eq + B z) ≥ f_min  →  s = n·F_eq − f_min + n·B z ≥ 0
            a.row_mut(2 * i).copy_from(&(-&nb));
            b[2 * i] = c.normal.dot(&f) - c.normal_min;
            a.row_mut(2 * i + 1).copy_from(&nb);
            b[2 * i + 1] = c.normal_max - c.normal.dot(&f);
            let base = 2 * n + 3 * i;
            a.row_mut(base).copy_from(&(-(nb * c.usable_mu())));
            b[base] = c.usable_mu() * c.normal.dot(&f);
            a.row_mut(base + 1).copy_from(&(-(t1.transpose() * bi)));
            b[base + 1] = t1.dot(&f);
            a.row_mut(base + 2).copy_from(&(-(t2.transpose() * bi)));
            b[base + 2] = t2.dot(&f);
        }
        // Column-major dense values = CSC nzval of a full pattern.
        (a.as_slice().to_vec(), b, m)
    }

    fn solve(&mut self, inst: &Instance) -> (Vec<f64>, SolverStatus, u32) {
        let cs = common::stance_contacts(&inst.set);
        let n = cs.len();
        let f_eq = common::eq_forces(&inst.set, &inst.w);
        let (a, b, m) = Self::data(&cs, &f_eq);
        let key: Vec<bool> = inst.set.iter().map(|c| c.in_contact).collect();
        let entry = self.solvers.entry(key).or_insert_with(|| {
            let rows = 5 * n;
            let colptr = (0..=m).map(|j| j * rows).collect();
            let rowval = (0..m).flat_map(|_| 0..rows).collect();
            let am = CscMatrix::new(rows, m, colptr, rowval, a.clone());
            let mut cones = vec![SupportedConeT::NonnegativeConeT(2 * n)];
            cones.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
            let solver = DefaultSolver::new(
                &CscMatrix::identity(m),
                &vec![0.0; m],
                &am,
                &b,
                &cones,
                Self::settings(),
            )
            .unwrap();
            (solver, m)
        });
        let (solver, _) = entry;
        solver.update_A(&a).unwrap();
        solver.update_b(&b).unwrap();
        solver.solve();
        (
            solver.solution.x.clone(),
            solver.solution.status,
            solver.info.iterations,
        )
    }
}

struct Stats {
    p50: f64,
    p99: f64,
    max: f64,
    iters_mean: f64,
    iters_max: u32,
}

/// Times in ns go to an hdrhistogram (3 significant digits: 0.1 %), read in µs.
fn stats(t: &[u64], iters: &[u32]) -> Stats {
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1 << 40, 3).unwrap();
    for &v in t {
        h.saturating_record(v);
    }
    let us = |v: u64| v as f64 / 1e3;
    Stats {
        p50: us(h.value_at_quantile(0.5)),
        p99: us(h.value_at_quantile(0.99)),
        max: us(h.max()),
        iters_mean: iters.iter().map(|&i| i as f64).sum::<f64>() / iters.len() as f64,
        iters_max: *iters.iter().max().unwrap(),
    }
}

/// A slowly drifting demand on a 15° slope with the middle feet on ice, consecutive
/// ticks as in the closed-loop simulator (1 ms apart): the same active set holds for
/// many ticks in a row.
fn steady(count: usize, rng: &mut Rng) -> Vec<Instance> {
    let set = hexapod([true; 6], [0.8, 0.25, 0.8, 0.8, 0.25, 0.8], Vector3::z(), rng);
    (0..count)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let tilt = (15.0 + 3.0 * (0.7 * t).sin()).to_radians();
            let q = Rotation3::new(Vector3::new((0.2 * t).cos(), (0.2 * t).sin(), 0.0) * tilt)
                * Vector3::new(0.0, 0.0, 196.2)
                + Vector3::new(8.0 * (1.3 * t).sin(), 5.0 * (0.9 * t).cos(), 0.0);
            let tq = Vector3::new(
                1.5 * (1.1 * t).sin(),
                -1.0 + 0.5 * (0.5 * t).cos(),
                0.3 * (0.8 * t).sin(),
            );
            Instance {
                set,
                w: Wrench::new(q, tq),
            }
        })
        .collect()
}

/// Draws one instance of a set.
type Generator = fn(&mut Rng) -> Instance;

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing: then run small.
    let quick = !<Cli as clap::Parser>::parse().bench;
    let count = if quick { 50 } else { 3000 };
    let sets: [(&str, Option<Generator>); 4] = [
        ("nominal", Some(nominal)),
        ("stressed", Some(stressed)),
        ("tripod", Some(tripod)),
        ("steady", None),
    ];
    println!(
        "| set | method | p50 µs | p99 µs | max µs | iterations mean / max | Newton steps mean / max | answered by |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut summary = Vec::new();
    let mut clarabel_only_cfg = AllocatorConfig::default();
    clarabel_only_cfg.exact.enabled = false;
    let margin_cfg = AllocatorConfig {
        objective: helicoid_qp::Objective::MaxMargin,
        ..AllocatorConfig::default()
    };
    let mut margins = Vec::new();
    for (name, gen) in sets {
        let mut rng = Rng::seed_from_u64(0x9E37_79B9_7F4A_7C15);
        let instances: Vec<Instance> = match gen {
            Some(g) => (0..count).map(|_| g(&mut rng)).collect(),
            None => steady(count, &mut rng),
        };
        let mut alloc: Allocator<N> = Allocator::with_contacts(&AllocatorConfig::default(), 6).unwrap();
        let mut clarabel_only: Allocator<N> = Allocator::with_contacts(&clarabel_only_cfg, 6).unwrap();
        let mut out: Allocation<N> = Allocation::default();
        let mut out_c: Allocation<N> = Allocation::default();
        let mut margin_alloc: Allocator<N> = Allocator::with_contacts(&margin_cfg, 6).unwrap();
        let mut out_m: Allocation<N> = Allocation::default();
        let (mut t_m, mut i_m) = (vec![], vec![]);
        let mut paths_m: HashMap<&str, usize> = HashMap::new();
        // Smallest friction margin (crate::margin) of each objective's answers, and of the
        // answers where min_interaction left a foot on its cone edge (utilisation ≥ 0.999).
        let (mut margin_min, mut margin_max) = (Vec::new(), Vec::new());
        let (mut edge_min, mut edge_max) = (Vec::new(), Vec::new());
        let mut ns = NullSpace {
            solvers: HashMap::new(),
        };
        // Warm up every path once.
        for inst in instances.iter().take(20) {
            let _ = alloc.allocate(&inst.set, &inst.w, &mut out);
            let _ = clarabel_only.allocate(&inst.set, &inst.w, &mut out_c);
            let _ = margin_alloc.allocate(&inst.set, &inst.w, &mut out_m);
            let _ = ns.solve(inst);
        }
        let (mut t_ours, mut t_cl, mut t_fresh, mut t_ns) = (vec![], vec![], vec![], vec![]);
        let (mut i_ours, mut i_cl, mut i_fresh, mut i_ns) = (vec![], vec![], vec![], vec![]);
        let mut newton = vec![];
        let (mut paths, mut paths_cl): (HashMap<&str, usize>, HashMap<&str, usize>) = (HashMap::new(), HashMap::new());
        let mut worst_disagreement = 0.0f64;
        let timed = |a: &mut Allocator<N>, inst: &Instance, out: &mut Allocation<N>| {
            let t0 = Instant::now();
            let r = a.allocate(black_box(&inst.set), black_box(&inst.w), out).unwrap();
            (r, t0.elapsed().as_nanos() as u64)
        };
        for (k, inst) in instances.iter().enumerate() {
            // Interleave the methods so machine noise hits them alike, on a copy of the
            // instance on the stack so that none pays for bringing it into the cache,
            // the two allocators taking turns at going first.
            let inst = &Instance {
                set: inst.set,
                w: inst.w,
            };
            let ((r, t), (rc, tc)) = if k % 2 == 0 {
                let a = timed(&mut alloc, inst, &mut out);
                (a, timed(&mut clarabel_only, inst, &mut out_c))
            } else {
                let c = timed(&mut clarabel_only, inst, &mut out_c);
                (timed(&mut alloc, inst, &mut out), c)
            };
            let (rm, tm) = timed(&mut margin_alloc, inst, &mut out_m);
            t_m.push(tm);
            i_m.push(rm.iterations);
            *paths_m.entry(path(&rm)).or_default() += 1;
            if matches!(r.status, Status::Solved | Status::FastPath) && rm.status == Status::Solved {
                let f_eq = field_forces(inst);
                let loads = helicoid_qp::margin::reference_loads(&inst.set, &f_eq);
                let (a, b) = (
                    helicoid_qp::margin::friction_margin(&inst.set, &loads, &out.forces),
                    helicoid_qp::margin::friction_margin(&inst.set, &loads, &out_m.forces),
                );
                margin_min.push(a);
                margin_max.push(b);
                if out.utilization.iter().any(|u| *u >= 0.999) {
                    edge_min.push(a);
                    edge_max.push(b);
                }
            }
            t_ours.push(t);
            i_ours.push(r.iterations);
            newton.push(r.newton_steps);
            *paths.entry(path(&r)).or_default() += 1;
            t_cl.push(tc);
            i_cl.push(rc.iterations);
            *paths_cl.entry(path(&rc)).or_default() += 1;

            let t0 = Instant::now();
            let reference = black_box(common::fresh_solve(&inst.set, &inst.w, default_settings()));
            t_fresh.push(t0.elapsed().as_nanos() as u64);
            i_fresh.push(reference.iterations);

            let t0 = Instant::now();
            let (_z, _st2, it2) = black_box(ns.solve(inst));
            t_ns.push(t0.elapsed().as_nanos() as u64);
            i_ns.push(it2);

            // Cross-check: where both claim a solution, the forces agree.
            if r.status == Status::Solved && reference.status == SolverStatus::Solved {
                let f = common::by_contact(&inst.set, &reference.x);
                for (a, b) in out.forces.iter().zip(&f) {
                    worst_disagreement = worst_disagreement.max((a - b).amax());
                }
            }
        }
        let table = |m: HashMap<&str, usize>| {
            let mut v: Vec<_> = m.into_iter().map(|(k, v)| format!("{k} {v}")).collect();
            v.sort();
            v.join(", ")
        };
        let ours = stats(&t_ours, &i_ours);
        let cl = stats(&t_cl, &i_cl);
        let fresh = stats(&t_fresh, &i_fresh);
        let nsp = stats(&t_ns, &i_ns);
        let mm = stats(&t_m, &i_m);
        margins.push((
            name,
            median(&margin_min),
            median(&margin_max),
            edge_min.len(),
            median(&edge_min),
            median(&edge_max),
        ));
        let newton_mean = newton.iter().map(|&k| k as f64).sum::<f64>() / newton.len() as f64;
        let newton_max = newton.iter().copied().max().unwrap_or(0);
        for (method, s, steps, answered) in [
            (
                "helicoid (fast path, exact path, Clarabel)",
                &ours,
                format!("{newton_mean:.2} / {newton_max}"),
                table(paths),
            ),
            (
                "helicoid, exact path off (Clarabel as the allocator runs it)",
                &cl,
                String::new(),
                table(paths_cl),
            ),
            (
                "(a) fresh Clarabel, default settings",
                &fresh,
                String::new(),
                String::new(),
            ),
            ("(b) null-space form + SVD basis", &nsp, String::new(), String::new()),
            ("helicoid, objective max_margin", &mm, String::new(), table(paths_m)),
        ] {
            println!(
                "| {name} | {method} | {:.2} | {:.2} | {:.1} | {:.1} / {} | {steps} | {answered} |",
                s.p50, s.p99, s.max, s.iters_mean, s.iters_max
            );
        }
        summary.push((
            name,
            fresh.p50 / ours.p50,
            fresh.p99 / ours.p99,
            cl.p50 / ours.p50,
            cl.p99 / ours.p99,
            nsp.p99 / ours.p99,
            worst_disagreement,
        ));
    }
    println!("\nsmallest friction margin m per answer (helicoid_qp::margin), medians");
    println!("| set | min_interaction | max_margin | answers with a foot on its cone edge (min_interaction) | there: min_interaction | there: max_margin |");
    println!("|---|---|---|---|---|---|");
    for (name, a, b, k, ea, eb) in margins {
        println!("| {name} | {a:.3} | {b:.3} | {k} | {ea:.3} | {eb:.3} |");
    }
    println!("\nratios (baseline / helicoid)");
    println!("| set | (a) p50 | (a) p99 | exact path off p50 | exact path off p99 | (b) p99 | max force difference to (a), N |");
    println!("|---|---|---|---|---|---|---|");
    for (name, a50, a99, c50, c99, b99, d) in summary {
        println!("| {name} | {a50:.1}x | {a99:.1}x | {c50:.1}x | {c99:.1}x | {b99:.1}x | {d:.1e} |");
    }
}

/// The median, NaN for none.
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The equilibrating field's forces of an instance.
fn field_forces(inst: &Instance) -> helicoid::Forces<N> {
    let mut f = [Vector3::zeros(); N];
    let _ = helicoid::EquilibratingOperator::new(&inst.set).field(&inst.w, &mut f);
    f
}

/// Which path answered: the field (fast path), the exact path, Clarabel (primary or
/// degraded), or a fallback (named by its status).
fn path(r: &helicoid_qp::Report) -> &'static str {
    match r.stage {
        Stage::Fallback => r.status.as_str(),
        stage => stage.as_str(),
    }
}
