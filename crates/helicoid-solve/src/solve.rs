//! `helicoid solve`: one allocation of a scenario, printed as a table or as JSON.

use crate::scenario::{Scenario, ScenarioError};
use helicoid::{Screw, Solvability};
use helicoid_qp::{Allocation, Allocator, Report};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Capacity of the offline tool: the same as the node's.
pub const CAPACITY: usize = helicoid::DEFAULT_CAPACITY;

/// The screw axis of the equilibrating field, for output.
#[derive(Debug, Serialize, PartialEq)]
pub struct ScrewOut {
    /// "helix", "translation" or "zero".
    pub kind: &'static str,
    /// Unit direction u (helix) or of Q (translation); zero otherwise.
    pub direction: [f64; 3],
    /// A point ρ on the axis, m (helix only; zero otherwise).
    pub point: [f64; 3],
    /// Pitch h, m (helix only; 0 otherwise: infinite for a translation).
    pub pitch: f64,
    /// Magnitude L = |ω|, N/m.
    pub magnitude: f64,
}

impl From<Screw> for ScrewOut {
    fn from(s: Screw) -> Self {
        match s {
            Screw::Zero => ScrewOut {
                kind: "zero",
                direction: [0.0; 3],
                point: [0.0; 3],
                pitch: 0.0,
                magnitude: 0.0,
            },
            Screw::Translation { direction } => ScrewOut {
                kind: "translation",
                direction: direction.into(),
                point: [0.0; 3],
                pitch: 0.0,
                magnitude: 0.0,
            },
            Screw::Helix { u, l, h, rho } => ScrewOut {
                kind: "helix",
                direction: u.into(),
                point: rho.into(),
                pitch: h,
                magnitude: l,
            },
        }
    }
}

/// The residual wrench, for output.
#[derive(Debug, Serialize, PartialEq)]
pub struct WrenchOut {
    /// N.
    pub force: [f64; 3],
    /// N·m about the origin.
    pub torque: [f64; 3],
}

/// The JSON object `helicoid solve --json` prints.
#[derive(Debug, Serialize, PartialEq)]
pub struct SolveOutput {
    /// fast_path, solved, degraded, timeout or solver_failed.
    pub status: &'static str,
    /// Contact names, in scenario order.
    pub names: Vec<String>,
    /// Stance flags.
    pub in_contact: Vec<bool>,
    /// Final forces [x, y, z], N, zeros for swing contacts.
    pub forces: Vec<[f64; 3]>,
    /// Equilibrating part of the forces.
    pub equilibrating: Vec<[f64; 3]>,
    /// Interaction part of the forces (zero net wrench).
    pub interaction: Vec<[f64; 3]>,
    /// Normal force n·F, N.
    pub normal_force: Vec<f64>,
    /// Friction utilisation ‖F_t‖/(μ s F_n).
    pub utilization: Vec<f64>,
    /// Whether the contact has a leg (`leg` in the scenario): its joint torques are
    /// then limited.
    pub has_leg: Vec<bool>,
    /// Joint torques τ = −Jᵀ F that hold each force, N·m, one per joint; zeros without
    /// a leg.
    pub joint_torques: Vec<[f64; 3]>,
    /// Torque utilisation max_k |τ_k| / τ_max,k, 1 at a limit; 0 without a leg.
    pub torque_utilization: Vec<f64>,
    /// w − G F.
    pub residual: WrenchOut,
    /// Rank of the grasp matrix of the stance contacts (6 when full).
    pub rank: u8,
    /// Which stage gave the forces: field (the fast path), exact, clarabel, degraded
    /// or fallback.
    pub path: &'static str,
    /// Newton steps of the exact path (0 when it did not run).
    pub newton_steps: u32,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the allocation, µs.
    pub solve_time_us: f64,
    /// Largest constraint violation over the stance contacts, N: positive when a force
    /// leaves its cone or normal-force limits by that much; zero or negative when every
    /// constraint holds, −max_violation being the smallest margin (0 with no stance).
    pub max_violation: f64,
    /// Largest joint-torque violation max_k |τ_k| − τ_max,k over the stance contacts
    /// with a leg, N·m: positive when a joint would exceed its limit by that much, zero
    /// or negative when every joint holds (−value the smallest margin); 0 when no
    /// stance contact has a leg.
    pub max_torque_violation: f64,
    /// The screw axis of the equilibrating field.
    pub screw_axis: ScrewOut,
}

/// Runs one allocation of the scenario at `path`.
pub fn solve_file(path: &Path) -> Result<SolveOutput, ScenarioError> {
    let scenario = Scenario::load(path)?;
    solve(&scenario)
}

/// Runs one allocation of `scenario` (after a warm-up allocation of the same
/// problem, so that the reported time is the steady-state time of the node).
pub fn solve(scenario: &Scenario) -> Result<SolveOutput, ScenarioError> {
    let (set, w) = scenario.build::<CAPACITY>()?;
    let mut alloc: Allocator<CAPACITY> = Allocator::with_contacts(&scenario.allocator_config(), set.len().max(1))
        .map_err(|e| match e {
            helicoid_qp::SetupError::Config(c) => ScenarioError::Allocator(c),
            other => ScenarioError::Setup(other),
        })?;
    let mut out: Allocation<CAPACITY> = Allocation::default();
    let invalid = |source| ScenarioError::Invalid {
        where_: String::new(),
        source,
    };
    // One allocation to warm caches and page in the solver, as the node does before
    // its loop starts; the second is reported, as a tick of the running node would be.
    alloc.allocate(&set, &w, &mut out).map_err(invalid)?;
    let report = alloc.allocate(&set, &w, &mut out).map_err(invalid)?;
    Ok(output(&set, &out, &report))
}

fn output(set: &helicoid::ContactSet<CAPACITY>, out: &Allocation<CAPACITY>, r: &Report) -> SolveOutput {
    let n = set.len();
    let v = |f: &helicoid::Forces<CAPACITY>| f[..n].iter().map(|x| [x.x, x.y, x.z]).collect::<Vec<_>>();
    SolveOutput {
        status: r.status.as_str(),
        names: set.iter().map(|c| c.name.as_str().to_owned()).collect(),
        in_contact: set.iter().map(|c| c.in_contact).collect(),
        forces: v(&out.forces),
        equilibrating: v(&out.equilibrating),
        interaction: v(&out.interaction),
        normal_force: out.normal_force[..n].to_vec(),
        utilization: out.utilization[..n].to_vec(),
        has_leg: set.iter().map(|c| c.leg.is_some()).collect(),
        joint_torques: v(&out.joint_torques),
        torque_utilization: out.torque_utilization[..n].to_vec(),
        residual: WrenchOut {
            force: r.residual.force.into(),
            torque: r.residual.torque.into(),
        },
        rank: match out.field.solvability {
            Solvability::Full => 6,
            Solvability::Deficient { rank, .. } => rank,
        },
        path: r.stage.as_str(),
        newton_steps: r.newton_steps,
        iterations: r.iterations,
        solve_time_us: r.solve_time_us,
        max_violation: r.max_violation,
        max_torque_violation: r.max_torque_violation,
        screw_axis: out.field.screw.into(),
    }
}

/// A readable table of `o`.
pub fn table(o: &SolveOutput) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "status {}   path {}   Newton steps {}   iterations {}   solve time {:.1} µs   rank {}   max violation {:.2e} N ({})",
        o.status,
        o.path,
        o.newton_steps,
        o.iterations,
        o.solve_time_us,
        o.rank,
        o.max_violation,
        violation_meaning(o.max_violation)
    );
    let legs = o.has_leg.iter().any(|l| *l);
    if legs {
        let _ = writeln!(
            s,
            "max torque violation {:.2e} N·m ({})",
            o.max_torque_violation,
            torque_violation_meaning(o.max_torque_violation)
        );
    }
    let _ = write!(
        s,
        "{:<10} {:>6} {:>27} {:>27} {:>27} {:>10} {:>9}",
        "contact",
        "stance",
        "force x y z [N]",
        "equilibrating x y z [N]",
        "interaction x y z [N]",
        "normal [N]",
        "util [1]"
    );
    if legs {
        let _ = write!(s, " {:>27} {:>11}", "joint torques 0 1 2 [N·m]", "t.util [1]");
    }
    s.push('\n');
    let f3 = |v: &[f64; 3]| format!("{:8.2} {:8.2} {:8.2}", v[0], v[1], v[2]);
    for i in 0..o.names.len() {
        let _ = write!(
            s,
            "{:<10} {:>6} {:>27} {:>27} {:>27} {:>10.2} {:>9.3}",
            o.names[i],
            if o.in_contact[i] { "yes" } else { "swing" },
            f3(&o.forces[i]),
            f3(&o.equilibrating[i]),
            f3(&o.interaction[i]),
            o.normal_force[i],
            o.utilization[i]
        );
        if legs {
            if o.has_leg[i] {
                let _ = write!(s, " {:>27} {:>11.3}", f3(&o.joint_torques[i]), o.torque_utilization[i]);
            } else {
                let _ = write!(s, " {:>27} {:>11}", "no leg", "-");
            }
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "residual force {} N   torque {} N·m",
        f3(&o.residual.force),
        f3(&o.residual.torque)
    );
    let a = &o.screw_axis;
    let _ = write!(s, "screw axis: {}", a.kind);
    if a.kind == "helix" {
        let _ = write!(
            s,
            "  u {}  point {} m  pitch {:.4} m  L {:.3} N/m",
            f3(&a.direction),
            f3(&a.point),
            a.pitch,
            a.magnitude
        );
    } else if a.kind == "translation" {
        let _ = write!(s, "  direction {}", f3(&a.direction));
    }
    s.push('\n');
    s.push_str(
        "forces: what the ground exerts on the robot at each contact, body frame; util: friction \
         utilisation |F_t| / (mu s F_n), 1 on the cone; torque about the frame origin\n",
    );
    if legs {
        s.push_str(
            "joint torques: tau = -J^T F that hold each force, one per joint; t.util: max_k |tau_k| / \
             tau_max,k, 1 at a limit\n",
        );
    }
    s
}

/// What the sign of `max_torque_violation` means, for the table.
fn torque_violation_meaning(v: f64) -> &'static str {
    if v > 0.0 {
        "positive: the worst joint exceeds its torque limit by this much"
    } else if v < 0.0 {
        "negative: every joint holds its torque limit, with at least this margin"
    } else {
        "zero: every joint holds its torque limit, the tightest exactly"
    }
}

/// What the sign of `max_violation` means, for the table.
fn violation_meaning(v: f64) -> &'static str {
    if v > 0.0 {
        "positive: the worst cone or normal-force limit is exceeded by this much"
    } else if v < 0.0 {
        "negative: every cone and normal-force limit holds, with at least this margin"
    } else {
        "zero: every cone and normal-force limit holds, the tightest exactly, or no stance contact"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped torque scenario (`config/scenarios/torque_limited.yaml`): a heavy
    /// body on long lever arms, the left middle leg's motors at 5 N·m.
    fn torque_limited() -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios/torque_limited.yaml");
        Scenario::load(&path).unwrap()
    }

    #[test]
    fn the_output_has_joint_torques_and_their_utilisation() {
        let s = torque_limited();
        let o = solve(&s).unwrap();
        assert_eq!(o.status, "solved");
        assert_eq!(o.path, "clarabel", "the exact path's answer exceeds a limit");
        assert!(o.has_leg.iter().all(|l| *l));
        assert!(o.max_torque_violation <= 5e-6, "{}", o.max_torque_violation);
        assert!(
            (o.torque_utilization[1] - 1.0).abs() < 1e-6,
            "{:?}",
            o.torque_utilization
        );
        assert!(o.torque_utilization.iter().all(|u| *u <= 1.0 + 1e-6));
        // τ = −Jᵀ F from the scenario's own Jacobian.
        let leg = s.contacts[1].leg.unwrap().leg();
        let f = nalgebra::Vector3::from(o.forces[1]);
        let t = leg.joint_torques(&f);
        for k in 0..3 {
            assert!((o.joint_torques[1][k] - t[k]).abs() < 1e-12);
        }
        // Without the legs the same demand is the field's, beyond the middle leg's limit.
        let mut free = s.clone();
        free.contacts.iter_mut().for_each(|c| c.leg = None);
        let f = solve(&free).unwrap();
        assert_eq!(f.status, "fast_path");
        assert!(f.has_leg.iter().all(|l| !*l) && f.torque_utilization.iter().all(|u| *u == 0.0));
        assert_eq!(f.max_torque_violation, 0.0);
        assert!(leg.torque_utilization(&nalgebra::Vector3::from(f.forces[1])) > 1.3);
        // The table shows them, with units, only when there are legs.
        let t = table(&o);
        assert!(t.contains("max torque violation"), "{t}");
        assert!(t.lines().nth(2).unwrap().contains("joint torques 0 1 2 [N·m]"), "{t}");
        assert!(
            t.contains("t.util [1]") && t.contains("t.util: max_k |tau_k| / tau_max,k"),
            "{t}"
        );
        let t = table(&f);
        assert!(!t.contains("torque violation") && !t.contains("t.util"), "{t}");
        // JSON carries them per contact.
        let v = serde_json::to_value(&o).unwrap();
        assert_eq!(v["joint_torques"].as_array().unwrap().len(), 6);
        assert_eq!(v["torque_utilization"].as_array().unwrap().len(), 6);
        assert!(v["max_torque_violation"].is_f64());
    }
}
