//! `helicoid solve` as a user runs it: every shipped scenario, and bad input; `--set`
//! overrides of `helicoid check-config` (those of `helicoid run`: node_e2e.rs).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn solve(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_helicoid"))
        .arg("solve")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn json(path: &Path) -> serde_json::Value {
    let (code, stdout, stderr) = solve(&["--json", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{}: {stderr}", path.display());
    serde_json::from_str(&stdout).unwrap()
}

#[test]
fn every_shipped_scenario_solves_with_the_expected_status() {
    let expected = [
        ("standing", "fast_path"),
        ("tripod", "fast_path"),
        ("slope", "solved"),
        ("ice_patch", "solved"),
        ("infeasible_push", "degraded"),
    ];
    for (name, status) in expected {
        let path = root().join(format!("config/scenarios/{name}.yaml"));
        let v = json(&path);
        assert_eq!(v["status"], status, "{name}");
        // Solved scenarios are the exact path's (certified), as in the node.
        if status == "solved" {
            assert_eq!(v["path"], "exact", "{name}");
        }
        let forces = v["forces"].as_array().unwrap();
        assert_eq!(forces.len(), 6, "{name}");
        for key in [
            "equilibrating",
            "interaction",
            "utilization",
            "residual",
            "iterations",
            "path",
            "newton_steps",
            "solve_time_us",
            "screw_axis",
        ] {
            assert!(!v[key].is_null(), "{name}: {key} missing");
        }
        // Swing contacts carry zeros; utilisation stays within the cone.
        for (i, f) in forces.iter().enumerate() {
            if v["in_contact"][i] == false {
                assert_eq!(f, &serde_json::json!([0.0, 0.0, 0.0]));
            }
            assert!(
                v["utilization"][i].as_f64().unwrap() <= 1.0 + 1e-6,
                "{name}: contact {i}"
            );
        }
        // The table form works too.
        let (code, table, _) = solve(&[path.to_str().unwrap()]);
        assert_eq!(code, 0);
        assert!(table.starts_with(&format!("status {status}")), "{table}");
    }
}

#[test]
fn json_and_yaml_scenarios_agree() {
    let yaml = root().join("config/scenarios/slope.yaml");
    let text = std::fs::read_to_string(&yaml).unwrap();
    let value: serde_json::Value = serde_norway::from_str(&text).unwrap();
    let dir = tempdir();
    let json_path = dir.join("slope.json");
    std::fs::write(&json_path, serde_json::to_string(&value).unwrap()).unwrap();
    assert_eq!(json(&yaml)["forces"], json(&json_path)["forces"]);
}

fn tempdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("helicoid-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_input_exits_non_zero_with_one_line_naming_the_field() {
    let base = "wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n";
    let dir = tempdir();
    let many: String = (0..9)
        .map(|i| format!("  - {{name: f{i}, position: [{i}, 0, 0]}}\n"))
        .collect();
    let cases: Vec<(&str, String, &str)> = vec![
        ("unparsable", "wrench: [".into(), "helicoid: "),
        (
            "unknown field",
            base.replace("name: a,", "name: a, colour: red,"),
            "unknown field `colour`",
        ),
        (
            "nan position",
            base.replace("[0.3, 0, 0]", "[.nan, 0, 0]"),
            "position is not finite",
        ),
        (
            "infinite wrench",
            base.replace("[0, 0, 30]", "[0, 0, .inf]"),
            "wrench: force is not finite",
        ),
        (
            "absurd wrench",
            base.replace("[0, 0, 30]", "[0, 0, 1e30]"),
            "wrench: force = 1e30 is outside",
        ),
        (
            "mu zero",
            base.replace("name: a,", "name: a, mu: 0,"),
            "mu = 0.0 must be greater than 0",
        ),
        (
            "mu negative",
            base.replace("name: a,", "name: a, mu: -0.5,"),
            "mu = -0.5 must be greater than 0",
        ),
        (
            "limits inverted",
            base.replace("name: b,", "name: b, normal_min: 50, normal_max: 10,"),
            "normal_min = 50 N is greater than normal_max = 10 N",
        ),
        (
            "zero normal",
            base.replace("name: c,", "name: c, normal: [0, 0, 0],"),
            "contacts[2] (c): contact 2: normal is zero",
        ),
        (
            "too many",
            format!("wrench: {{force: [0, 0, 30]}}\ncontacts:\n{many}"),
            "9 contacts exceed the capacity of 8",
        ),
        ("missing wrench", "contacts: []".into(), "missing field `wrench`"),
        (
            "bad budget",
            format!("{base}allocator: {{time_budget_us: -3}}"),
            "allocator.time_budget_us = -3.0 is outside",
        ),
    ];
    for (what, text, needle) in cases {
        let path = dir.join("bad.yaml");
        std::fs::write(&path, text).unwrap();
        let (code, stdout, stderr) = solve(&[path.to_str().unwrap()]);
        assert_eq!(code, 2, "{what}: {stderr}");
        assert!(stdout.is_empty(), "{what}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{what}: {stderr}");
        assert!(stderr.contains(needle), "{what}: {stderr}");
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    }
    let (code, _, stderr) = solve(&["/nonexistent/scenario.yaml"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("cannot read"), "{stderr}");
}

/// `helicoid check-config FILE --set ...`: exit code, stdout, stderr.
fn check_config(file: &Path, set: &[&str]) -> (i32, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_helicoid"));
    cmd.arg("check-config").arg(file);
    for s in set {
        cmd.args(["--set", s]);
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn set_overrides_the_file_and_bad_overrides_name_their_key() {
    let file = root().join("config/hexapod.yaml");
    let (code, stdout, stderr) = check_config(&file, &["control.rate_hz=250", "legs.lf.mu=0.3"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("valid (6 legs, 250 Hz)"), "{stdout}");
    for (set, needle) in [
        ("control.rate=250", "--set control.rate: unknown field `rate`"),
        ("bogus.x=1", "--set bogus.x: unknown field `bogus`"),
        (
            "control.rate_hz=fast",
            "--set control.rate_hz: invalid type: string \"fast\"",
        ),
        ("control.rate_hz=-5", "control.rate_hz = -5.0 is outside"),
        (
            "legs.list.1.mu=0.3",
            "--set legs.list.1.mu: a leg is addressed by its name: use legs.lm.mu",
        ),
        ("legs.zz.mu=0.3", "--set legs.zz.mu: no leg is named \"zz\""),
        ("control.rate_hz=[1,", "control.rate_hz: value \"[1,\" is not YAML"),
        ("control.rate_hz", "\"control.rate_hz\" is not key.path=value"),
    ] {
        let (code, stdout, stderr) = check_config(&file, &[set]);
        assert_eq!(code, 2, "{set}: {stderr}");
        assert!(stdout.is_empty(), "{set}");
        assert!(stderr.contains(needle), "{set}: {stderr}");
        assert!(!stderr.contains("panicked"), "{set}: {stderr}");
    }
}

/// Writes `text` to a scenario file of its own and runs `helicoid solve` (table) on it.
fn solve_text(tag: &str, text: &str) -> (i32, String, String) {
    let path = tempdir().join(format!("{tag}.yaml"));
    std::fs::write(&path, text).unwrap();
    solve(&[path.to_str().unwrap()])
}

const THREE_FEET: &str = "wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n";

#[test]
fn duplicate_contact_names_are_refused_as_the_node_config_refuses_them() {
    let (code, stdout, stderr) = solve_text("duplicate", &THREE_FEET.replace("name: c,", "name: a,"));
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert_eq!(
        stderr.trim_end(),
        format!(
            "helicoid: {}: contacts[2].name: duplicate name \"a\"",
            tempdir().join("duplicate.yaml").display()
        )
    );
}

#[test]
fn an_inverted_limit_in_defaults_is_reported_against_defaults() {
    let text = THREE_FEET.replace("contacts:", "defaults: {normal_min: 50, normal_max: 10}\ncontacts:");
    let (code, _, stderr) = solve_text("defaults", &text);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(": defaults: normal_min = 50 N is greater than normal_max = 10 N"),
        "{stderr}"
    );
    assert!(!stderr.contains("contacts["), "{stderr}");
    // A contact's own inverted override is still that contact's.
    let (code, _, stderr) = solve_text(
        "override",
        &THREE_FEET.replace("name: b,", "name: b, normal_min: 50, normal_max: 10,"),
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("contacts[1] (b): "), "{stderr}");
}

#[test]
fn the_table_explains_the_sign_of_max_violation() {
    // Standing: every force strictly inside its cone and limits, so the value is a margin.
    let standing = root().join("config/scenarios/standing.yaml");
    let v = json(&standing);
    let margin = v["max_violation"].as_f64().unwrap();
    assert!(margin < 0.0, "{margin}");
    let (code, table, _) = solve(&[standing.to_str().unwrap()]);
    assert_eq!(code, 0);
    let first = table.lines().next().unwrap();
    assert!(
        first.contains(&format!("max violation {margin:.2e} N (negative: every cone and normal-force limit holds, with at least this margin)")),
        "{first}"
    );
}

#[test]
fn every_column_of_the_table_has_its_unit() {
    let (code, table, _) = solve(&[root().join("config/scenarios/slope.yaml").to_str().unwrap()]);
    assert_eq!(code, 0);
    let header = table.lines().nth(1).unwrap();
    for column in [
        "force x y z [N]",
        "equilibrating x y z [N]",
        "interaction x y z [N]",
        "normal [N]",
        "util [1]",
    ] {
        assert!(header.contains(column), "{column}: {header}");
    }
    assert!(
        table.contains("util: friction utilisation |F_t| / (mu s F_n)"),
        "{table}"
    );
}

#[test]
fn the_wrench_torque_defaults_to_zero() {
    // docs/design.md documents `wrench: {force}` alone as valid: the torque is optional.
    let with = THREE_FEET.replace("{force: [0, 0, 30]}", "{force: [0, 0, 30], torque: [0, 0, 0]}");
    let path_with = tempdir().join("with_torque.yaml");
    let path_without = tempdir().join("without_torque.yaml");
    std::fs::write(&path_with, with).unwrap();
    std::fs::write(&path_without, THREE_FEET).unwrap();
    let a = json(&path_with);
    let b = json(&path_without);
    assert_eq!(a["forces"], b["forces"]);
    // ...and a torque that is given is used.
    let pitched = tempdir().join("pitched.yaml");
    std::fs::write(
        &pitched,
        THREE_FEET.replace("{force: [0, 0, 30]}", "{force: [0, 0, 30], torque: [0, 2, 0]}"),
    )
    .unwrap();
    assert_ne!(json(&pitched)["forces"], b["forces"]);
}
