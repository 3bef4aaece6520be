//! The C header `include/helicoid_ipc.h` against the Rust payloads: compiled with the
//! system C compiler, every offset and size compared.

use helicoid_ipc::{ContactSample, ContactSampleV2, ContactState, ContactStateV2, ForceSetpoints};
use std::mem::{offset_of, size_of};
use std::process::Command;

#[test]
fn c_header_matches_the_rust_layout() {
    let dir = std::env::temp_dir().join(format!("helicoid-c-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("layout.c");
    let header = concat!(env!("CARGO_MANIFEST_DIR"), "/include/helicoid_ipc.h");
    std::fs::write(
        &src,
        format!(
            r#"#include <stdio.h>
#include <stddef.h>
#include "{header}"
#define P(t, f) printf(#t "." #f " %zu\n", offsetof(t, f))
int main(void) {{
  printf("sample %zu\nstate %zu\nsetpoints %zu\n", sizeof(helicoid_contact_sample), sizeof(helicoid_contact_state), sizeof(helicoid_force_setpoints));
  P(helicoid_contact_sample, normal); P(helicoid_contact_sample, in_contact); P(helicoid_contact_sample, has_mu); P(helicoid_contact_sample, mu);
  P(helicoid_contact_state, contact_count); P(helicoid_contact_state, sequence); P(helicoid_contact_state, stamp_ns);
  P(helicoid_contact_state, wrench_force); P(helicoid_contact_state, wrench_torque); P(helicoid_contact_state, contacts);
  P(helicoid_force_setpoints, status); P(helicoid_force_setpoints, contact_count); P(helicoid_force_setpoints, input_sequence);
  P(helicoid_force_setpoints, input_stamp_ns); P(helicoid_force_setpoints, stamp_ns); P(helicoid_force_setpoints, forces);
  P(helicoid_force_setpoints, normal_force); P(helicoid_force_setpoints, utilization); P(helicoid_force_setpoints, in_contact);
  P(helicoid_force_setpoints, residual_force); P(helicoid_force_setpoints, residual_torque); P(helicoid_force_setpoints, iterations);
  P(helicoid_force_setpoints, solve_time_us);
  printf("sample_v2 %zu\nstate_v2 %zu\nversion_v2 %d\n", sizeof(helicoid_contact_sample_v2), sizeof(helicoid_contact_state_v2), HELICOID_CONTACT_STATE_V2_VERSION);
  P(helicoid_contact_sample_v2, normal); P(helicoid_contact_sample_v2, in_contact); P(helicoid_contact_sample_v2, has_mu);
  P(helicoid_contact_sample_v2, has_normal_range); P(helicoid_contact_sample_v2, has_leg); P(helicoid_contact_sample_v2, _pad);
  P(helicoid_contact_sample_v2, mu); P(helicoid_contact_sample_v2, normal_min); P(helicoid_contact_sample_v2, normal_max);
  P(helicoid_contact_sample_v2, jacobian); P(helicoid_contact_sample_v2, torque_max);
  P(helicoid_contact_state_v2, contact_count); P(helicoid_contact_state_v2, sequence); P(helicoid_contact_state_v2, stamp_ns);
  P(helicoid_contact_state_v2, wrench_force); P(helicoid_contact_state_v2, wrench_torque); P(helicoid_contact_state_v2, contacts);
  return 0;
}}
"#
        ),
    )
    .unwrap();
    let exe = dir.join("layout");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let st = Command::new(&cc)
        .arg("-std=c11")
        .arg("-Wall")
        .arg("-Werror")
        .arg("-o")
        .arg(&exe)
        .arg(&src)
        .status()
        .expect("a C compiler");
    assert!(st.success(), "{cc} failed");
    let out = String::from_utf8(Command::new(&exe).output().unwrap().stdout).unwrap();
    let c: std::collections::HashMap<&str, usize> = out
        .lines()
        .map(|l| l.split_once(' ').map(|(k, v)| (k, v.parse().unwrap())).unwrap())
        .collect();
    let rust = [
        ("sample", size_of::<ContactSample>()),
        ("state", size_of::<ContactState>()),
        ("setpoints", size_of::<ForceSetpoints>()),
        ("helicoid_contact_sample.normal", offset_of!(ContactSample, normal)),
        (
            "helicoid_contact_sample.in_contact",
            offset_of!(ContactSample, in_contact),
        ),
        ("helicoid_contact_sample.has_mu", offset_of!(ContactSample, has_mu)),
        ("helicoid_contact_sample.mu", offset_of!(ContactSample, mu)),
        (
            "helicoid_contact_state.contact_count",
            offset_of!(ContactState, contact_count),
        ),
        ("helicoid_contact_state.sequence", offset_of!(ContactState, sequence)),
        ("helicoid_contact_state.stamp_ns", offset_of!(ContactState, stamp_ns)),
        (
            "helicoid_contact_state.wrench_force",
            offset_of!(ContactState, wrench_force),
        ),
        (
            "helicoid_contact_state.wrench_torque",
            offset_of!(ContactState, wrench_torque),
        ),
        ("helicoid_contact_state.contacts", offset_of!(ContactState, contacts)),
        ("helicoid_force_setpoints.status", offset_of!(ForceSetpoints, status)),
        (
            "helicoid_force_setpoints.contact_count",
            offset_of!(ForceSetpoints, contact_count),
        ),
        (
            "helicoid_force_setpoints.input_sequence",
            offset_of!(ForceSetpoints, input_sequence),
        ),
        (
            "helicoid_force_setpoints.input_stamp_ns",
            offset_of!(ForceSetpoints, input_stamp_ns),
        ),
        (
            "helicoid_force_setpoints.stamp_ns",
            offset_of!(ForceSetpoints, stamp_ns),
        ),
        ("helicoid_force_setpoints.forces", offset_of!(ForceSetpoints, forces)),
        (
            "helicoid_force_setpoints.normal_force",
            offset_of!(ForceSetpoints, normal_force),
        ),
        (
            "helicoid_force_setpoints.utilization",
            offset_of!(ForceSetpoints, utilization),
        ),
        (
            "helicoid_force_setpoints.in_contact",
            offset_of!(ForceSetpoints, in_contact),
        ),
        (
            "helicoid_force_setpoints.residual_force",
            offset_of!(ForceSetpoints, residual_force),
        ),
        (
            "helicoid_force_setpoints.residual_torque",
            offset_of!(ForceSetpoints, residual_torque),
        ),
        (
            "helicoid_force_setpoints.iterations",
            offset_of!(ForceSetpoints, iterations),
        ),
        (
            "helicoid_force_setpoints.solve_time_us",
            offset_of!(ForceSetpoints, solve_time_us),
        ),
    ];
    let rust_v2 = [
        ("sample_v2", size_of::<ContactSampleV2>()),
        ("state_v2", size_of::<ContactStateV2>()),
        ("version_v2", helicoid_ipc::CONTACT_STATE_V2_VERSION as usize),
        ("helicoid_contact_sample_v2.normal", offset_of!(ContactSampleV2, normal)),
        (
            "helicoid_contact_sample_v2.in_contact",
            offset_of!(ContactSampleV2, in_contact),
        ),
        ("helicoid_contact_sample_v2.has_mu", offset_of!(ContactSampleV2, has_mu)),
        (
            "helicoid_contact_sample_v2.has_normal_range",
            offset_of!(ContactSampleV2, has_normal_range),
        ),
        (
            "helicoid_contact_sample_v2.has_leg",
            offset_of!(ContactSampleV2, has_leg),
        ),
        ("helicoid_contact_sample_v2._pad", offset_of!(ContactSampleV2, _pad)),
        ("helicoid_contact_sample_v2.mu", offset_of!(ContactSampleV2, mu)),
        (
            "helicoid_contact_sample_v2.normal_min",
            offset_of!(ContactSampleV2, normal_min),
        ),
        (
            "helicoid_contact_sample_v2.normal_max",
            offset_of!(ContactSampleV2, normal_max),
        ),
        (
            "helicoid_contact_sample_v2.jacobian",
            offset_of!(ContactSampleV2, jacobian),
        ),
        (
            "helicoid_contact_sample_v2.torque_max",
            offset_of!(ContactSampleV2, torque_max),
        ),
        (
            "helicoid_contact_state_v2.contact_count",
            offset_of!(ContactStateV2, contact_count),
        ),
        (
            "helicoid_contact_state_v2.sequence",
            offset_of!(ContactStateV2, sequence),
        ),
        (
            "helicoid_contact_state_v2.stamp_ns",
            offset_of!(ContactStateV2, stamp_ns),
        ),
        (
            "helicoid_contact_state_v2.wrench_force",
            offset_of!(ContactStateV2, wrench_force),
        ),
        (
            "helicoid_contact_state_v2.wrench_torque",
            offset_of!(ContactStateV2, wrench_torque),
        ),
        (
            "helicoid_contact_state_v2.contacts",
            offset_of!(ContactStateV2, contacts),
        ),
    ];
    for (k, v) in rust.into_iter().chain(rust_v2) {
        assert_eq!(c.get(k), Some(&v), "{k}");
    }
    assert_eq!(c.len(), rust.len() + rust_v2.len(), "every C line is checked");
    std::fs::remove_dir_all(&dir).unwrap();
}
