//! The bad-input matrix (`common/bad_input.rs`) through the core library and the
//! allocator, through `helicoid solve` (the binary, on a scenario file) and through the
//! node's controller. Every row has one defined outcome per layer; none panics and
//! none yields a non-finite number. The real node process gets the payload rows in
//! `node_e2e.rs`.

#[path = "common/bad_input.rs"]
mod matrix;

use helicoid::{Contact, ContactSet, InputError, Name, Wrench};
use helicoid_ipc::ContactState;
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::result::{Status, TickResult};
use helicoid_qp::{cone, Allocation, Allocator, AllocatorConfig};
use matrix::{Case, Foot, Lib, Node, NodeOnly};
use nalgebra::Vector3;
use std::process::Command;

/// Constraint tolerance: Clarabel's 1e-7 feasibility tolerance scaled to ~100 N.
const TOL_N: f64 = 1e-4;

fn contact(i: usize, f: &Foot) -> Result<Contact, InputError> {
    let (normal_min, normal_max) = f.limits.unwrap_or((2.0, 150.0));
    Contact {
        name: Name::new(&format!("f{i}")).unwrap(),
        position: Vector3::from(f.p),
        normal: Vector3::from(f.n),
        mu: f.mu.unwrap_or(0.6),
        friction_safety: 0.9,
        normal_min,
        normal_max,
        in_contact: f.stance,
        leg: None,
    }
    .validated(i)
}

/// The library's answer to a case: its status name, or the error's message.
fn library(c: &Case) -> Result<&'static str, String> {
    let mut set: ContactSet<8> = ContactSet::new();
    for (i, f) in c.feet.iter().enumerate() {
        set.push(contact(i, f).map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?;
    }
    let w = Wrench::new(Vector3::from(c.force), Vector3::from(c.torque));
    w.validate().map_err(|e| e.to_string())?;
    let cfg = AllocatorConfig {
        time_budget_us: 1e5,
        ..AllocatorConfig::default()
    };
    let mut alloc: Allocator<8> = Allocator::with_contacts(&cfg, set.len().max(1)).unwrap();
    let mut out: Allocation<8> = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).map_err(|e| e.to_string())?;
    let all = out.forces.iter().chain(&out.equilibrating).chain(&out.interaction);
    assert!(all.flatten().all(|x| x.is_finite()), "{}: non-finite forces", c.name);
    assert!(r.solve_time_us.is_finite() && r.max_violation.is_finite(), "{}", c.name);
    for (i, k) in set.iter().enumerate() {
        if !k.in_contact {
            assert_eq!(out.forces[i], Vector3::zeros(), "{}: swing contact {i} loaded", c.name);
        } else {
            let v = cone::violation(k, &out.forces[i]);
            assert!(
                v <= TOL_N,
                "{}: contact {i} outside its cone or limits by {v} N",
                c.name
            );
        }
    }
    if r.status.meets_wrench() {
        let res = r.residual.force.norm() + r.residual.torque.norm();
        assert!(res < 1e-4, "{}: {} but residual {res}", c.name, r.status.as_str());
    }
    Ok(r.status.as_str())
}

fn yaml_f(x: f64) -> String {
    if x.is_nan() {
        ".nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { ".inf" } else { "-.inf" }.into()
    } else {
        format!("{x:?}")
    }
}

fn yaml_v(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", yaml_f(v[0]), yaml_f(v[1]), yaml_f(v[2]))
}

/// The case as a `helicoid solve` scenario file.
fn scenario(c: &Case) -> String {
    let mut s = format!(
        "wrench: {{force: {}, torque: {}}}\ncontacts:\n",
        yaml_v(&c.force),
        yaml_v(&c.torque)
    );
    for (i, f) in c.feet.iter().enumerate() {
        s += &format!(
            "  - {{name: f{i}, position: {}, normal: {}, in_contact: {}",
            yaml_v(&f.p),
            yaml_v(&f.n),
            f.stance
        );
        if let Some(mu) = f.mu {
            s += &format!(", mu: {}", yaml_f(mu));
        }
        if let Some((lo, hi)) = f.limits {
            s += &format!(", normal_min: {}, normal_max: {}", yaml_f(lo), yaml_f(hi));
        }
        s += "}\n";
    }
    s
}

#[test]
fn every_row_has_its_outcome_in_the_library() {
    for c in matrix::cases() {
        let got = library(&c);
        match (c.lib, &got) {
            (Lib::Err(needle), Err(msg)) => assert!(msg.contains(needle), "{}: {msg:?} lacks {needle:?}", c.name),
            (Lib::Ok(allowed), Ok(status)) => assert!(allowed.contains(status), "{}: {status}", c.name),
            _ => panic!("{}: expected {:?}, got {got:?}", c.name, c.lib),
        }
    }
}

#[test]
fn every_row_has_its_outcome_in_helicoid_solve() {
    let dir = std::env::temp_dir().join(format!("helicoid-matrix-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (k, c) in matrix::cases().iter().enumerate() {
        let path = dir.join(format!("case{k}.yaml"));
        std::fs::write(&path, scenario(c)).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_helicoid"))
            .args(["solve", "--json"])
            .arg(&path)
            .output()
            .unwrap();
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert!(!stderr.contains("panicked"), "{}: {stderr}", c.name);
        match c.lib {
            Lib::Err(needle) => {
                assert_eq!(out.status.code(), Some(2), "{}: {stdout} {stderr}", c.name);
                assert!(stdout.is_empty(), "{}", c.name);
                assert_eq!(stderr.trim_end().lines().count(), 1, "{}: {stderr}", c.name);
                assert!(stderr.contains(needle), "{}: {stderr:?} lacks {needle:?}", c.name);
            }
            Lib::Ok(allowed) => {
                assert_eq!(out.status.code(), Some(0), "{}: {stderr}", c.name);
                // serde_json writes a non-finite float as null.
                assert!(!stdout.contains("null"), "{}: {stdout}", c.name);
                let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
                let status = v["status"].as_str().unwrap();
                assert!(allowed.contains(&status), "{}: {status}", c.name);
                assert_eq!(v["forces"].as_array().unwrap().len(), c.feet.len(), "{}", c.name);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

const MS: u64 = 1_000_000;

fn controller() -> Controller {
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    // Outcomes, not timing: a budget no loaded test machine can miss.
    cfg.allocator.time_budget_us = 1e5;
    Controller::new(&cfg).unwrap()
}

/// Every number the node would put on the wire is finite, and the forces obey the
/// cones and the configured limits (2 to 150 N) whenever the status promises it.
fn check_output(name: &str, r: &TickResult) {
    let vecs = r
        .forces
        .iter()
        .chain(&r.equilibrating)
        .chain(&r.interaction)
        .chain(&r.positions);
    assert!(vecs.flatten().all(|x| x.is_finite()), "{name}: non-finite forces");
    assert!(
        r.normal_force
            .iter()
            .chain(&r.utilization)
            .chain(&r.usable_mu)
            .all(|x| x.is_finite())
            && r.residual
                .force
                .iter()
                .chain(r.residual.torque.iter())
                .all(|x| x.is_finite())
            && r.solve_time_us.is_finite(),
        "{name}: non-finite output"
    );
    if matches!(r.status, Status::FastPath | Status::Solved | Status::Degraded) {
        for i in 0..r.contact_count {
            if r.in_contact[i] {
                assert!(
                    r.utilization[i] <= 1.0 + 1e-6,
                    "{name}: contact {i} utilisation {}",
                    r.utilization[i]
                );
                assert!(
                    (2.0 - TOL_N..=150.0 + TOL_N).contains(&r.normal_force[i]),
                    "{name}: contact {i} normal force {}",
                    r.normal_force[i]
                );
            } else {
                assert_eq!(r.forces[i], Vector3::zeros(), "{name}: swing contact {i} loaded");
            }
        }
    }
}

#[test]
fn every_row_has_its_outcome_in_the_node_controller() {
    let mut ctrl = controller();
    let mut out = TickResult::default();
    let valid = matrix::payload(&matrix::cases()[0], 1, 0);
    let mut t = 10 * MS;
    let mut seq = 1;
    let step = |ctrl: &mut Controller, s: &ContactState, t: &mut u64, out: &mut TickResult| {
        *t += MS;
        let s = ContactState { stamp_ns: *t, ..*s };
        ctrl.step(Some(&s), *t, 0, out);
    };
    step(&mut ctrl, &valid, &mut t, &mut out);
    assert_eq!(out.status, Status::FastPath);
    for c in matrix::cases() {
        let good = out;
        let rejected = ctrl.counters().rejected;
        seq += 1;
        let s = matrix::payload(&c, seq, 0);
        match c.node {
            Node::Ok(allowed) => {
                step(&mut ctrl, &s, &mut t, &mut out);
                assert!(
                    allowed.contains(&out.status.as_str()),
                    "{}: {}",
                    c.name,
                    out.status.as_str()
                );
                assert_eq!(ctrl.counters().rejected, rejected, "{}", c.name);
            }
            Node::Reject(code) => {
                step(&mut ctrl, &s, &mut t, &mut out);
                assert_eq!(out.status, Status::RejectedInput, "{}", c.name);
                assert_eq!(ctrl.counters().last_fault, Some(code), "{}", c.name);
                assert_eq!(ctrl.counters().rejected, rejected + 1, "{}", c.name);
                assert_eq!(out.forces, good.forces, "{}: the last good forces are kept", c.name);
            }
            Node::Config {
                normal_min,
                normal_max,
                needle,
            } => {
                let text = DEFAULT_CONFIG
                    .replace("normal_min: 2.0 ", &format!("normal_min: {normal_min} "))
                    .replace("normal_max: 150.0 ", &format!("normal_max: {normal_max} "));
                assert_ne!(text, DEFAULT_CONFIG);
                let e = NodeConfig::from_yaml(&text).and_then(|c| c.validate().map(|()| c));
                let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
                assert!(msg.contains(needle), "{}: {msg:?} lacks {needle:?}", c.name);
                assert!(msg.starts_with("legs."), "{}: {msg:?} names no key", c.name);
                continue;
            }
        }
        check_output(c.name, &out);
    }
}

#[test]
fn node_only_rows_have_their_outcome_in_the_node_controller() {
    let mut ctrl = controller();
    let mut out = TickResult::default();
    let mut t = 1000 * MS;
    let mut seq = 10;
    for (name, damage, expect) in matrix::node_only() {
        // A valid sample first, so that each row starts from a served state.
        t += MS;
        ctrl.step(Some(&matrix::payload(&matrix::cases()[0], seq, t)), t, 0, &mut out);
        assert_eq!(out.status, Status::FastPath, "{name}: setup");
        let good = out;
        let before = ctrl.counters();
        t += MS;
        let s = matrix::damaged(damage, seq + 1, seq, t);
        ctrl.step(Some(&s), t, 0, &mut out);
        check_output(name, &out);
        let after = ctrl.counters();
        match expect {
            NodeOnly::Reject(code) => {
                assert_eq!(out.status, Status::RejectedInput, "{name}");
                assert_eq!(after.last_fault, Some(code), "{name}");
                assert_eq!(after.rejected, before.rejected + 1, "{name}");
            }
            NodeOnly::Stale => {
                assert_eq!(out.status, Status::FastPath, "{name}");
                assert_eq!(after.stale, before.stale + 1, "{name}");
                assert_eq!(after.rejected, before.rejected, "{name}");
            }
        }
        assert_eq!(out.forces, good.forces, "{name}: the sample must not be used");
        seq += 2;
    }
}

/// A value of `tests/bad_parameter_sets.json`: `[type, text]`.
fn parameter_value(kind: &str, text: &str) -> ros2_client::parameters::ParameterValue {
    use ros2_client::parameters::ParameterValue as V;
    let number = |t: &str| match t {
        "nan" => f64::NAN,
        "inf" => f64::INFINITY,
        "-inf" => f64::NEG_INFINITY,
        t => t.parse().unwrap_or_else(|e| panic!("{t}: {e}")),
    };
    match kind {
        "double" => V::Double(number(text)),
        "integer" => V::Integer(text.parse().unwrap_or_else(|e| panic!("{text}: {e}"))),
        "bool" => V::Boolean(text == "true"),
        "string" => V::String(text.into()),
        "not_set" => V::NotSet,
        other => panic!("unknown value type {other}"),
    }
}

/// The parameter rows of the matrix through `LiveConfig`, the path a ROS 2 parameter set
/// takes in the node (`tests/test_ros_rclpy.py` sends the same rows to the node process):
/// refused rows give their reason and change nothing the loop sees; the others apply.
#[test]
fn every_parameter_row_has_its_outcome() {
    use helicoid_node::{live::LiveConfig, reload::ReloadCounters};
    use ros2_client::parameters::Parameter;
    use std::sync::{atomic::Ordering, Arc};

    let table: serde_json::Value =
        serde_json::from_str(include_str!("../../../tests/bad_parameter_sets.json")).expect("the table");
    let rows = table["rows"].as_array().expect("rows");
    assert!(rows.len() >= 15);
    let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    for row in rows {
        let name = row["name"].as_str().unwrap();
        let sets: Vec<Parameter> = row["sets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| Parameter {
                name: s[0].as_str().unwrap().into(),
                value: parameter_value(s[1].as_str().unwrap(), s[2].as_str().unwrap()),
            })
            .collect();
        let (live_in, mut live_out) =
            triple_buffer::triple_buffer(&helicoid_node::config::LiveUpdate::new(&cfg.live().unwrap()).unwrap());
        let counters = Arc::new(ReloadCounters::default());
        let mut live = LiveConfig::new(cfg.clone(), live_in, Arc::clone(&counters));
        let before = *live_out.read().live();
        let atomic = row["atomic"].as_bool().unwrap_or(false);
        let results: Vec<Result<(), String>> = if atomic {
            vec![live.set_parameters(&sets).map_err(|e| e.to_string())]
        } else {
            sets.iter()
                .map(|p| live.set_parameters(std::slice::from_ref(p)).map_err(|e| e.to_string()))
                .collect()
        };
        match row["refused"].as_str() {
            Some(needle) => {
                for r in &results {
                    let reason = r.as_ref().expect_err(name);
                    assert!(reason.contains(needle), "{name}: {reason:?} lacks {needle:?}");
                }
                assert_eq!(
                    *live_out.read().live(),
                    before,
                    "{name}: a refused set changed the live parameters"
                );
                assert_eq!(live.running(), &cfg, "{name}");
                assert_eq!(
                    counters.rejected.load(Ordering::Relaxed),
                    results.len() as u64,
                    "{name}"
                );
            }
            None => {
                assert!(results.iter().all(Result::is_ok), "{name}: {results:?}");
                assert_eq!(counters.applied.load(Ordering::Relaxed), results.len() as u64, "{name}");
                for p in &sets {
                    assert_eq!(
                        helicoid_node::params::get(live.running(), &p.name).as_ref(),
                        Some(&p.value),
                        "{name}: {}",
                        p.name
                    );
                }
            }
        }
    }
}

/// The version-2 rows through the node's controller: each is refused on the same path as a
/// bad version-1 sample (status `rejected_input`, a payload fault, the last good forces
/// kept), its error naming contact and field; a valid version-2 sample between them is used.
#[test]
fn v2_rows_have_their_outcome_in_the_node_controller() {
    use helicoid_node::controller::{Input, SampleFault};
    let mut ctrl = controller();
    let mut out = TickResult::default();
    let mut t = 1000 * MS;
    let mut seq = 10;
    for (name, damage, needle) in matrix::v2_rows() {
        t += MS;
        let valid = matrix::payload_v2(seq, t);
        assert_eq!(valid.validate(), Ok(()), "{name}: setup");
        ctrl.step_input(Some(Input::V2(&valid)), t, 0, &mut out);
        assert_eq!(out.status, Status::FastPath, "{name}: setup");
        assert_eq!(out.input_version, 2, "{name}");
        assert!(out.normal_force[2] <= 100.0 + TOL_N, "{name}: the v2 range holds");
        let good = out;
        let before = ctrl.counters();
        t += MS;
        let s = matrix::damaged_v2(damage, seq + 1, t);
        ctrl.step_input(Some(Input::V2(&s)), t, 0, &mut out);
        check_output(name, &out);
        let after = ctrl.counters();
        assert_eq!(out.status, Status::RejectedInput, "{name}");
        assert_eq!(
            after.last_fault,
            Some(helicoid_node::controller::SampleFaultCode::Payload),
            "{name}"
        );
        assert_eq!(after.rejected, before.rejected + 1, "{name}");
        assert_eq!(out.forces, good.forces, "{name}: the sample must not be used");
        match ctrl.last_fault() {
            Some(SampleFault::Payload(e)) => {
                let msg = e.to_string();
                assert!(msg.contains(needle), "{name}: {msg:?} lacks {needle:?}");
            }
            other => panic!("{name}: {other:?}"),
        }
        seq += 2;
    }
}

/// The ROS-argument rows of the matrix (`tests/bad_ros_args.json`) through
/// `helicoid_node::ros_args`, the path `helicoid run|check-config ... --ros-args` takes
/// (`tests/test_ros_args.py` runs the same rows through the binary): each is refused with
/// its reason, whether when the arguments are read or when they are applied.
#[test]
fn every_ros_argument_row_is_refused() {
    let table: serde_json::Value =
        serde_json::from_str(include_str!("../../../tests/bad_ros_args.json")).expect("the table");
    let rows = table["rows"].as_array().expect("rows");
    assert!(rows.len() >= 15);
    for row in rows {
        let name = row["name"].as_str().unwrap();
        let needle = row["refused"].as_str().unwrap();
        let argv = ["helicoid", "run", "--ros-args"].into_iter().map(String::from).chain(
            row["args"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a.as_str().unwrap().to_string()),
        );
        let outcome = helicoid_node::ros_args::split(argv)
            .map_err(|e| e.to_string())
            .and_then(|(_, ros)| {
                helicoid_node::ros_args::configure(DEFAULT_CONFIG, &[], &ros).map_err(|e| e.to_string())
            });
        let reason = outcome.expect_err(name);
        assert!(reason.contains(needle), "{name}: {reason:?} lacks {needle:?}");
    }
}
