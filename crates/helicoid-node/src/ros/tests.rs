//! Unit tests of the ROS output: configuration, message filling, diagnostics, markers.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use helicoid::{Name, Screw, Wrench};
use helicoid_msgs::{
    builtin_interfaces::Time, diagnostic_msgs::DiagnosticStatus, visualization_msgs::Marker, FootForces,
};
use nalgebra::Vector3;

use super::*;
use super::{diagnostics::*, foot_forces::*, markers::*};
use crate::result::{StatsSnapshot, Status, TickResult};

fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
    let m: HashMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    move |k: &str| m.get(k).cloned()
}

fn no_env(_: &str) -> Option<String> {
    None
}

#[test]
fn defaults_are_valid_and_documented_values() {
    let c = RosConfig::default();
    assert_eq!(c.node_name, "helicoid");
    assert_eq!(c.namespace, "/");
    assert_eq!(c.domain_id, None);
    assert_eq!(c.frame_id, "base_link");
    assert!(!c.localhost_only);
    assert_eq!(c.foot_forces_topic, "foot_forces");
    assert_eq!(c.diagnostics_topic, "/diagnostics");
    assert_eq!(c.markers_topic, "~/markers");
    assert!(c.remappings.is_empty() && c.rosout);
    // Relative and private names resolve against the node, absolute ones stay.
    assert_eq!(c.resolve_topic(&c.foot_forces_topic).unwrap(), "/foot_forces");
    assert_eq!(c.resolve_topic(&c.markers_topic).unwrap(), "/helicoid/markers");
    assert_eq!(
        c.resolve_service("~/get_parameters").unwrap(),
        "/helicoid/get_parameters"
    );
    let moved = RosConfig {
        namespace: "/hex1".into(),
        node_name: "legs".into(),
        remappings: vec!["foot_forces:=forces".into(), "rosservice://~/get_parameters:=/p".into()],
        ..c.clone()
    };
    moved.validate_with_env(&no_env).unwrap();
    assert_eq!(moved.resolve_topic(&moved.foot_forces_topic).unwrap(), "/hex1/forces");
    assert_eq!(moved.resolve_topic(&moved.markers_topic).unwrap(), "/hex1/legs/markers");
    assert_eq!(moved.resolve_topic(&moved.diagnostics_topic).unwrap(), "/diagnostics");
    assert_eq!(moved.resolve_service("~/get_parameters").unwrap(), "/p");
    assert_eq!(
        moved.resolve_topic("~/get_parameters").unwrap(),
        "/hex1/legs/get_parameters"
    );
    assert_eq!(c.foot_forces_qos.reliability, Reliability::Reliable);
    assert_eq!(c.foot_forces_qos.depth, 1);
    assert_eq!(c.diagnostics_rate_hz, 1.0);
    assert_eq!(c.markers_rate_hz, 10.0);
    assert_eq!(c.publish_rate_hz, None);
    assert_eq!(c.marker_force_scale_m_per_n, 0.01);
    c.validate_with_env(&no_env).unwrap();
}

#[test]
fn yaml_round_trip_defaults_and_unknown_keys() {
    let c: RosConfig = serde_norway::from_str("domain_id: 7\nfoot_forces_qos: {reliability: best_effort}\n").unwrap();
    assert_eq!(c.domain_id, Some(7));
    assert_eq!(c.foot_forces_qos.reliability, Reliability::BestEffort);
    assert_eq!(c.foot_forces_qos.depth, 1);
    assert_eq!(c.node_name, "helicoid");
    let back: RosConfig = serde_norway::from_str(&serde_norway::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    assert!(serde_norway::from_str::<RosConfig>("domian_id: 3\n").is_err());
    assert!(serde_norway::from_str::<RosConfig>("foot_forces_qos: {depht: 3}\n").is_err());
    assert!(serde_norway::from_str::<RosConfig>("foot_forces_qos: {reliability: sometimes}\n").is_err());
}

fn err_of(c: &RosConfig) -> RosConfigError {
    c.validate_with_env(&no_env).unwrap_err()
}

#[test]
fn validation_names_the_yaml_key() {
    let d = RosConfig::default();
    let cases: Vec<(RosConfig, &str)> = vec![
        (
            RosConfig {
                node_name: "".into(),
                ..d.clone()
            },
            "node_name",
        ),
        (
            RosConfig {
                node_name: "9lives".into(),
                ..d.clone()
            },
            "node_name",
        ),
        (
            RosConfig {
                node_name: "a-b".into(),
                ..d.clone()
            },
            "node_name",
        ),
        (
            RosConfig {
                namespace: "robot".into(),
                ..d.clone()
            },
            "namespace",
        ),
        (
            RosConfig {
                namespace: "/robot/".into(),
                ..d.clone()
            },
            "namespace",
        ),
        (
            RosConfig {
                namespace: "/ro bot".into(),
                ..d.clone()
            },
            "namespace",
        ),
        (
            RosConfig {
                domain_id: Some(233),
                ..d.clone()
            },
            "domain_id",
        ),
        (
            RosConfig {
                frame_id: "".into(),
                ..d.clone()
            },
            "frame_id",
        ),
        (
            RosConfig {
                frame_id: "/base_link".into(),
                ..d.clone()
            },
            "frame_id",
        ),
        (
            RosConfig {
                frame_id: "base link".into(),
                ..d.clone()
            },
            "frame_id",
        ),
        (
            RosConfig {
                foot_forces_topic: "foot~forces".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "/foot_forces/".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "/a//b".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "/a/1b".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "/a__b".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "~x".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_topic: "/".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                diagnostics_topic: "/diag-nostics".into(),
                ..d.clone()
            },
            "diagnostics_topic",
        ),
        (
            RosConfig {
                markers_topic: "/{ns}/m".into(),
                ..d.clone()
            },
            "markers_topic",
        ),
        (
            RosConfig {
                markers_topic: "/diagnostics".into(),
                ..d.clone()
            },
            "markers_topic",
        ),
        (
            RosConfig {
                diagnostics_topic: "/foot_forces".into(),
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                foot_forces_qos: QosConfig {
                    depth: 0,
                    ..Default::default()
                },
                ..d.clone()
            },
            "foot_forces_qos.depth",
        ),
        (
            RosConfig {
                publish_rate_hz: Some(0.0),
                ..d.clone()
            },
            "publish_rate_hz",
        ),
        (
            RosConfig {
                remappings: vec!["__ns:=/x".into()],
                ..d.clone()
            },
            "remappings",
        ),
        (
            RosConfig {
                remappings: vec!["a/*:=b".into()],
                ..d.clone()
            },
            "remappings",
        ),
        (
            RosConfig {
                remappings: vec!["foot_forces:=/diagnostics".into()],
                ..d.clone()
            },
            "foot_forces_topic",
        ),
        (
            RosConfig {
                publish_rate_hz: Some(1001.0),
                ..d.clone()
            },
            "publish_rate_hz",
        ),
        (
            RosConfig {
                publish_rate_hz: Some(f64::NAN),
                ..d.clone()
            },
            "publish_rate_hz",
        ),
        (
            RosConfig {
                diagnostics_rate_hz: 0.0,
                ..d.clone()
            },
            "diagnostics_rate_hz",
        ),
        (
            RosConfig {
                diagnostics_rate_hz: 100.5,
                ..d.clone()
            },
            "diagnostics_rate_hz",
        ),
        (
            RosConfig {
                markers_rate_hz: -1.0,
                ..d.clone()
            },
            "markers_rate_hz",
        ),
        (
            RosConfig {
                markers_rate_hz: f64::INFINITY,
                ..d.clone()
            },
            "markers_rate_hz",
        ),
        (
            RosConfig {
                marker_force_scale_m_per_n: 0.0,
                ..d.clone()
            },
            "marker_force_scale_m_per_n",
        ),
        (
            RosConfig {
                marker_cone_height_m: f64::NAN,
                ..d.clone()
            },
            "marker_cone_height_m",
        ),
        (
            RosConfig {
                marker_axis_length_m: -1.0,
                ..d.clone()
            },
            "marker_axis_length_m",
        ),
    ];
    for (c, key) in cases {
        let e = err_of(&c);
        assert_eq!(e.key, key, "{c:?} gave {e}");
        assert!(e.to_string().starts_with(&format!("ros.{key}: ")), "{e}");
    }
}

#[test]
fn valid_variants_pass() {
    let d = RosConfig::default();
    for c in [
        RosConfig {
            namespace: "/robot1".into(),
            ..d.clone()
        },
        RosConfig {
            namespace: "/a/b_c".into(),
            ..d.clone()
        },
        RosConfig {
            domain_id: Some(0),
            ..d.clone()
        },
        RosConfig {
            domain_id: Some(232),
            ..d.clone()
        },
        RosConfig {
            foot_forces_topic: "/robot1/foot_forces".into(),
            ..d.clone()
        },
        RosConfig {
            publish_rate_hz: Some(1000.0),
            ..d.clone()
        },
        RosConfig {
            diagnostics_rate_hz: 100.0,
            markers_rate_hz: 0.5,
            ..d.clone()
        },
        RosConfig {
            frame_id: "body".into(),
            ..d.clone()
        },
    ] {
        c.validate_with_env(&no_env).unwrap();
    }
}

#[test]
fn domain_id_and_localhost_from_env() {
    let c = RosConfig::default();
    assert_eq!(c.effective_domain_id_with_env(&no_env), 0);
    assert_eq!(c.effective_domain_id_with_env(&env_of(&[("ROS_DOMAIN_ID", "42")])), 42);
    assert_eq!(c.effective_domain_id_with_env(&env_of(&[("ROS_DOMAIN_ID", " 7 ")])), 7);
    assert_eq!(c.effective_domain_id_with_env(&env_of(&[("ROS_DOMAIN_ID", "")])), 0);
    c.validate_with_env(&env_of(&[("ROS_DOMAIN_ID", "")])).unwrap();
    let bad = env_of(&[("ROS_DOMAIN_ID", "300")]);
    assert_eq!(c.effective_domain_id_with_env(&bad), 0);
    let e = c.validate_with_env(&bad).unwrap_err();
    assert_eq!(e.key, "domain_id");
    assert!(e.to_string().contains("ROS_DOMAIN_ID"), "{e}");
    assert_eq!(
        c.validate_with_env(&env_of(&[("ROS_DOMAIN_ID", "x")])).unwrap_err().key,
        "domain_id"
    );
    // The configuration wins over the environment, which is then not checked.
    let set = RosConfig {
        domain_id: Some(5),
        ..c.clone()
    };
    assert_eq!(set.effective_domain_id_with_env(&env_of(&[("ROS_DOMAIN_ID", "42")])), 5);
    set.validate_with_env(&bad).unwrap();

    assert!(!c.effective_localhost_only_with_env(&no_env));
    assert!(c.effective_localhost_only_with_env(&env_of(&[("ROS_LOCALHOST_ONLY", "1")])));
    assert!(!c.effective_localhost_only_with_env(&env_of(&[("ROS_LOCALHOST_ONLY", "0")])));
    assert!(c.effective_localhost_only_with_env(&env_of(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")])));
    assert!(!c.effective_localhost_only_with_env(&env_of(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])));
    let lo = RosConfig {
        localhost_only: true,
        ..c
    };
    assert!(lo.effective_localhost_only_with_env(&no_env));
}

#[test]
fn qos_profiles_never_block() {
    use ros2_client::qos::{History, Reliability as R, WhenFull};
    let be = QosConfig {
        reliability: Reliability::BestEffort,
        depth: 1,
    }
    .profile();
    assert_eq!(be.reliability, R::BestEffort);
    assert_eq!(be.history, History::KeepLast { depth: 1 });
    let rel = QosConfig {
        depth: 5,
        ..QosConfig::default()
    }
    .profile();
    assert_eq!(
        rel.reliability,
        R::Reliable {
            when_full: WhenFull::Fail
        }
    );
    assert_eq!(rel.history, History::KeepLast { depth: 5 });
}

#[test]
fn topic_names_map_to_absolute_dds_names() {
    let node = ros2_client::NodeName::new("/robot1", "helicoid").unwrap();
    let n = check_absolute_name("/foot_forces").unwrap();
    assert_eq!(n.to_dds_name("rt", &node, ""), "rt/foot_forces");
    let n = check_absolute_name("/helicoid/markers").unwrap();
    assert_eq!(n.to_dds_name("rt", &node, ""), "rt/helicoid/markers");
}

#[test]
fn output_status_codes_match_the_message_constants() {
    for s in Status::ALL {
        let name = FootForces::status_name(s as u8).unwrap();
        assert_eq!(name, format!("STATUS_{}", s.as_str().to_uppercase()));
    }
    assert_eq!(FootForces::STATUSES.len(), Status::ALL.len());
}

/// `FootForces.fallback` is 1 + `Fallback::index`, and each constant's name is the
/// fallback's (`iterate` is the solver's last iterate: `FALLBACK_LAST_ITERATE`).
#[test]
fn fallback_codes_match_the_message_constants() {
    use helicoid_qp::Fallback;
    assert_eq!(fallback_code(None), FootForces::FALLBACK_NONE);
    assert_eq!(FootForces::FALLBACKS.len(), 1 + Fallback::ALL.len());
    for f in Fallback::ALL {
        let name = FootForces::fallback_name(fallback_code(Some(f))).unwrap();
        let want = match f {
            Fallback::Iterate => "FALLBACK_LAST_ITERATE".to_string(),
            _ => format!("FALLBACK_{}", f.as_str().to_uppercase()),
        };
        assert_eq!(name, want);
    }
    assert_eq!(fallback_code(Some(Fallback::Warm)), FootForces::FALLBACK_WARM);
    assert_eq!(fallback_code(Some(Fallback::Cold)), FootForces::FALLBACK_COLD);
    assert_eq!(
        fallback_code(Some(Fallback::Iterate)),
        FootForces::FALLBACK_LAST_ITERATE
    );
}

fn legs() -> Vec<String> {
    ["left_front", "rf", "lh_leg", "right_hind"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// A result with 4 contacts, the second in swing (with junk values that must not leak);
/// contacts 0, 1 (swing) and 3 have legs, contact 0 at a torque limit; contact 2 has no leg
/// (junk torques that must not leak).
fn sample_result() -> TickResult {
    let mut r = TickResult {
        tick: 1234,
        wall_ns: 1_700_000_000_250_000_000,
        mono_ns: 99,
        input_sequence: 77,
        input_stamp_ns: 5_000_000_123,
        status: Status::Solved,
        contact_count: 4,
        iterations: 9,
        solve_time_us: 31.5,
        residual: Wrench::new(Vector3::new(0.0, 0.0, 1e-9), Vector3::new(-1e-12, 0.0, 2.0)),
        screw: Screw::Helix {
            u: Vector3::new(0.0, 0.0, 1.0),
            l: 4.5,
            h: 0.003,
            rho: Vector3::new(0.01, -0.02, 0.0),
        },
        ..TickResult::default()
    };
    for (i, n) in legs().iter().enumerate() {
        let k = i as f64;
        r.names[i] = Name::new(n).unwrap();
        r.positions[i] = Vector3::new(0.3 - 0.2 * k, 0.15 * k, -0.4);
        r.normals[i] = Vector3::z();
        r.usable_mu[i] = 0.5;
        r.in_contact[i] = i != 1;
        r.forces[i] = Vector3::new(1.0 + k, -0.5 * k, 30.0 + k);
        r.equilibrating[i] = Vector3::new(0.5, 0.25 * k, 29.0);
        r.interaction[i] = r.forces[i] - r.equilibrating[i];
        r.normal_force[i] = 30.0 + k;
        r.utilization[i] = 0.1 * (k + 1.0);
        r.has_leg[i] = i != 2;
        r.joint_torques[i] = Vector3::new(-1.0 + k, 2.5, 0.5 * k);
        r.torque_utilization[i] = [1.0, 7.0, 3.0, 0.06][i];
        r.torque_limited[i] = i != 3;
    }
    r
}

#[test]
fn foot_forces_are_filled_field_by_field() {
    let mut f = FootForcesFill::new("body", &legs());
    assert_eq!(f.msg().contacts.len(), 4);
    assert_eq!(f.msg().status, FootForces::STATUS_NO_INPUT);
    let r = sample_result();
    f.fill(&r);
    let m = f.msg();
    assert_eq!(m.header.frame_id, "body");
    assert_eq!(m.header.stamp, Time::new(1_700_000_000, 250_000_000));
    assert_eq!(m.input_sequence, 77);
    assert_eq!(m.input_stamp, Time::new(5, 123));
    assert_eq!(m.status, FootForces::STATUS_SOLVED);
    assert_eq!(m.iterations, 9);
    assert_eq!(m.solve_time_us, 31.5);
    assert_eq!(m.residual.force.z, 1e-9);
    assert_eq!(m.residual.torque.x, -1e-12);
    assert_eq!(m.residual.torque.z, 2.0);
    assert!(!m.screw_translation);
    assert_eq!(m.screw_axis_direction.z, 1.0);
    assert_eq!(m.screw_axis_point.y, -0.02);
    assert_eq!(m.screw_pitch, 0.003);
    assert_eq!(m.screw_magnitude, 4.5);
    for (i, c) in m.contacts.iter().enumerate() {
        assert_eq!(c.name, legs()[i]);
        assert_eq!(c.position, Point3::p(&r.positions[i]));
        if i == 1 {
            assert!(!c.in_contact);
            assert_eq!(<[f64; 3]>::from(c.force), [0.0; 3]);
            assert_eq!(<[f64; 3]>::from(c.equilibrating), [0.0; 3]);
            assert_eq!(<[f64; 3]>::from(c.interaction), [0.0; 3]);
            assert_eq!(c.normal_force, 0.0);
            assert_eq!(c.friction_utilization, 0.0);
            // A swing foot's leg stays known; it holds no torque.
            assert!(c.has_leg);
            assert_eq!(
                (c.joint_torques, c.torque_utilization, c.torque_limited),
                ([0.0; 3], 0.0, false)
            );
        } else if i == 2 {
            assert!(c.in_contact && !c.has_leg);
            assert_eq!(
                (c.joint_torques, c.torque_utilization, c.torque_limited),
                ([0.0; 3], 0.0, false)
            );
        } else {
            assert!(c.has_leg);
            assert_eq!(c.joint_torques, <[f64; 3]>::from(r.joint_torques[i]));
            assert_eq!(c.torque_utilization, r.torque_utilization[i]);
            assert_eq!(c.torque_limited, i == 0);
        }
        if c.in_contact {
            assert!(c.in_contact);
            assert_eq!(<[f64; 3]>::from(c.force), <[f64; 3]>::from(r.forces[i]));
            assert_eq!(<[f64; 3]>::from(c.equilibrating), <[f64; 3]>::from(r.equilibrating[i]));
            assert_eq!(<[f64; 3]>::from(c.interaction), <[f64; 3]>::from(r.interaction[i]));
            assert_eq!(c.normal_force, r.normal_force[i]);
            assert_eq!(c.friction_utilization, r.utilization[i]);
        }
        for v in [c.force, c.equilibrating, c.interaction] {
            assert!(v.x.is_finite() && v.y.is_finite() && v.z.is_finite());
        }
        assert!(c.joint_torques.iter().all(|t| t.is_finite()) && c.torque_utilization.is_finite());
    }
    assert_eq!(m.fallback, FootForces::FALLBACK_NONE);
    assert!(!f.name_mismatch);
    // The message round-trips through CDR as it goes on the wire.
    let bytes = helicoid_msgs::cdr::to_payload(m).unwrap();
    assert_eq!(&helicoid_msgs::cdr::from_payload::<FootForces>(&bytes).unwrap(), m);
}

#[test]
fn refilling_reuses_the_buffers_and_clears_missing_contacts() {
    let mut f = FootForcesFill::new("base_link", &legs());
    f.fill(&sample_result());
    let names_ptr: Vec<*const u8> = f.msg().contacts.iter().map(|c| c.name.as_ptr()).collect();
    let vec_ptr = f.msg().contacts.as_ptr();
    let frame_ptr = f.msg().header.frame_id.as_ptr();
    // Fewer contacts than configured, a translation field, another status.
    let mut r = sample_result();
    r.contact_count = 2;
    r.status = Status::InputTimeout;
    r.screw = Screw::Translation {
        direction: Vector3::new(0.0, 0.0, 1.0),
    };
    f.fill(&r);
    let m = f.msg();
    assert_eq!(m.contacts.as_ptr(), vec_ptr);
    assert_eq!(m.header.frame_id.as_ptr(), frame_ptr);
    for (c, p) in m.contacts.iter().zip(names_ptr) {
        assert_eq!(c.name.as_ptr(), p);
    }
    assert_eq!(m.status, FootForces::STATUS_INPUT_TIMEOUT);
    assert!(m.contacts[0].in_contact);
    for c in &m.contacts[2..] {
        assert!(!c.in_contact);
        assert_eq!(<[f64; 3]>::from(c.force), [0.0; 3]);
        assert_eq!(<[f64; 3]>::from(c.position), [0.0; 3]);
    }
    assert!(m.screw_translation);
    assert_eq!(m.screw_axis_direction.z, 1.0);
    assert_eq!(<[f64; 3]>::from(m.screw_axis_point), [0.0; 3]);
    assert_eq!((m.screw_pitch, m.screw_magnitude), (0.0, 0.0));
    // The zero field is a translation with a zero direction.
    r.screw = Screw::Zero;
    f.fill(&r);
    assert!(f.msg().screw_translation);
    assert_eq!(<[f64; 3]>::from(f.msg().screw_axis_direction), [0.0; 3]);
    // Contacts beyond the result's have no leg.
    let m = f.msg();
    assert!(
        m.contacts[0].has_leg
            && m.contacts[2..]
                .iter()
                .all(|c| !c.has_leg && c.joint_torques == [0.0; 3])
    );
    // A fallback answered.
    r.status = Status::Timeout;
    r.fallback = Some(helicoid_qp::Fallback::Cold);
    f.fill(&r);
    assert_eq!(f.msg().fallback, FootForces::FALLBACK_COLD);
    // Default (no input yet): zero forces, status no_input, no fallback, no legs.
    f.fill(&TickResult::default());
    assert_eq!(f.msg().status, FootForces::STATUS_NO_INPUT);
    assert_eq!(f.msg().fallback, FootForces::FALLBACK_NONE);
    assert!(f
        .msg()
        .contacts
        .iter()
        .all(|c| !c.in_contact && c.force.z == 0.0 && !c.has_leg));
}

#[test]
fn a_name_mismatch_is_flagged() {
    let mut f = FootForcesFill::new("b", &legs());
    let mut r = sample_result();
    r.names[3] = Name::new("other").unwrap();
    f.fill(&r);
    assert!(f.name_mismatch);
    assert_eq!(f.msg().contacts[3].name, "right_hind");
}

fn stats(ticks: u64, overruns: u64) -> StatsSnapshot {
    StatsSnapshot {
        ticks,
        overruns,
        status_counts: [ticks, 0, 0, 0, 0, 0, 0, 0],
        wakeup_us: [10.0, 80.0, 300.0, 900.0],
        compute_us: [5.0, 20.0, 40.0, 70.0],
        input_age_us: [100.0, 200.0, 300.0, 400.0],
        rate_hz: 1000.0,
        realtime: [true, false, true, true],
        ..Default::default()
    }
}

fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> &'a str {
    &s.values
        .iter()
        .find(|kv| kv.key == key)
        .unwrap_or_else(|| panic!("no key {key}"))
        .value
}

#[test]
fn diagnostics_levels_and_keys() {
    let t0 = Instant::now();
    let mut b = DiagnosticsBuilder::new("/helicoid", Duration::from_secs(1));
    let own = PublisherCounts::default();
    let mut r = sample_result();
    r.tick = 0;
    // No tick yet: ERROR.
    let a = b.build(t0, Time::ZERO, &StatsSnapshot::default(), &TickResult::default(), &own);
    assert_eq!(a.status.len(), 2);
    assert_eq!(a.status[0].name, LOOP_STATUS_NAME);
    assert_eq!(a.status[1].name, ALLOCATOR_STATUS_NAME);
    assert_eq!(a.status[0].level, DiagnosticStatus::ERROR);
    // Ticking, status solved: OK, with every statistic.
    r.tick = 1000;
    let a = b.build(t0 + Duration::from_millis(500), Time::ZERO, &stats(1000, 0), &r, &own);
    let l = &a.status[0];
    assert_eq!(l.level, DiagnosticStatus::OK, "{}", l.message);
    assert_eq!(l.hardware_id, "/helicoid");
    assert_eq!(value(l, "ticks"), "1000");
    assert_eq!(value(l, "wakeup latency p50 (µs)"), "10.000");
    assert_eq!(value(l, "wakeup latency p99 (µs)"), "80.000");
    assert_eq!(value(l, "wakeup latency p99.9 (µs)"), "300.000");
    assert_eq!(value(l, "wakeup latency max (µs)"), "900.000");
    assert_eq!(value(l, "compute time p99 (µs)"), "20.000");
    assert_eq!(value(l, "input age max (µs)"), "400.000");
    assert_eq!(value(l, "rate (Hz)"), "1000.000");
    assert_eq!(value(l, "trigger"), "input");
    assert_eq!(value(l, "ticks woken by input"), "0");
    assert_eq!(value(l, "SCHED_FIFO"), "false");
    assert_eq!(value(l, "mlockall"), "true");
    assert_eq!(value(l, "input version"), "none", "no sample taken yet");
    let mut v2 = stats(1000, 0);
    v2.input_version = 2;
    v2.samples_by_version = [3, 997];
    let a2 = DiagnosticsBuilder::new("/helicoid", Duration::from_secs(1)).build(t0, Time::ZERO, &v2, &r, &own);
    assert_eq!(value(&a2.status[0], "input version"), "2");
    assert_eq!(value(&a2.status[0], "samples version 1"), "3");
    assert_eq!(value(&a2.status[0], "samples version 2"), "997");
    for key in [
        "overruns",
        "rejected samples",
        "stale samples",
        "reloads applied",
        "reloads rejected",
        "cpu affinity",
        "timer slack",
    ] {
        value(l, key);
    }
    let al = &a.status[1];
    assert_eq!(al.level, DiagnosticStatus::OK);
    assert_eq!(value(al, "fast_path"), "1000");
    assert_eq!(value(al, "answered by the warm fallback"), "0");
    assert_eq!(value(al, "last fallback"), "none");
    value(al, "answered by the solver's last iterate");
    value(al, "answered by the cold fallback");
    for s in Status::ALL {
        value(al, s.as_str());
    }
    // Overruns grew: WARN.
    r.tick = 2000;
    let a = b.build(t0 + Duration::from_millis(1500), Time::ZERO, &stats(2000, 3), &r, &own);
    assert_eq!(a.status[0].level, DiagnosticStatus::WARN);
    assert!(a.status[0].message.contains("3 overruns"), "{}", a.status[0].message);
    // Same overrun count, but an input timeout: WARN.
    r.tick = 3000;
    r.status = Status::InputTimeout;
    let a = b.build(t0 + Duration::from_millis(2500), Time::ZERO, &stats(3000, 3), &r, &own);
    assert_eq!(a.status[0].level, DiagnosticStatus::WARN);
    assert!(a.status[0].message.contains("input_timeout"));
    // Timeouts counted by the allocator: its status WARNs.
    r.status = Status::Solved;
    r.tick = 4000;
    let mut s = stats(4000, 3);
    s.status_counts[Status::Timeout as usize] = 2;
    let a = b.build(t0 + Duration::from_millis(3500), Time::ZERO, &s, &r, &own);
    assert_eq!(a.status[0].level, DiagnosticStatus::OK);
    assert_eq!(a.status[1].level, DiagnosticStatus::WARN);
    assert!(a.status[1].message.contains("2 timeout"));
    // No tick for longer than the stall window: ERROR.
    let a = b.build(t0 + Duration::from_millis(5000), Time::ZERO, &s, &r, &own);
    assert_eq!(a.status[0].level, DiagnosticStatus::ERROR);
    assert!(a.status[0].message.contains("no tick"));
}

#[test]
fn markers_for_stance_swing_and_the_axis() {
    let settings = MarkerSettings {
        force_scale_m_per_n: 0.01,
        cone_height_m: 0.1,
        axis_length_m: 1.0,
        lifetime_s: 1.0,
    };
    let mut b = MarkerBuilder::new("base_link", settings);
    let r = sample_result();
    let stamp = Time::new(1, 2);
    let a = b.build(stamp, &r);
    let of = |a: &helicoid_msgs::visualization_msgs::MarkerArray, ns: &str| -> Vec<Marker> {
        a.markers.iter().filter(|m| m.ns == ns).cloned().collect()
    };
    let arrows = of(&a, NS_FORCES);
    let cones = of(&a, NS_CONES);
    let axis = of(&a, NS_AXIS);
    let torques = of(&a, NS_TORQUE);
    // Torque texts for the stance contacts with a leg: 0 (at its limit) and 3.
    assert_eq!(torques.iter().map(|m| m.id).collect::<Vec<_>>(), [0, 3]);
    for t in &torques {
        assert_eq!(t.r#type, Marker::TEXT_VIEW_FACING);
        assert_eq!(t.scale.z, TORQUE_TEXT_HEIGHT_M);
        let p = r.positions[t.id as usize];
        assert_eq!(t.pose.position, Point3::p(&(p - Vector3::z() * TORQUE_TEXT_OFFSET_M)));
    }
    assert_eq!(torques[0].text, "τ LIMIT 100%");
    assert_eq!((torques[0].color.r, torques[0].color.g), (1.0, 0.0), "red at the limit");
    assert_eq!(torques[1].text, "τ 6%");
    assert!(
        torques[1].color.g > 0.8 && torques[1].color.r < 0.1,
        "green well inside"
    );
    // Contacts 0, 2, 3 in stance; 1 never shown, so no DELETE for it.
    assert_eq!(arrows.iter().map(|m| m.id).collect::<Vec<_>>(), [0, 2, 3]);
    assert_eq!(cones.len(), 3);
    assert_eq!(axis.len(), 1);
    for m in &a.markers {
        assert_eq!(m.header.frame_id, "base_link");
        assert_eq!(m.header.stamp, stamp);
        assert_eq!(m.action, Marker::ADD);
        for p in &m.points {
            assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
        }
    }
    let a0 = &arrows[0];
    assert_eq!(a0.r#type, Marker::ARROW);
    assert_eq!(a0.points.len(), 2);
    assert_eq!(a0.points[0], Point3::p(&r.positions[0]));
    let tip = r.positions[0] + r.forces[0] * 0.01;
    assert!((a0.points[1].z - tip.z).abs() < 1e-12 && (a0.points[1].x - tip.x).abs() < 1e-12);
    // The cone: apex at the contact, rim at height max(0.1, F_n * scale), radius mu * height.
    let c0 = &cones[0];
    assert_eq!(c0.r#type, Marker::TRIANGLE_LIST);
    assert_eq!(c0.points.len(), 3 * CONE_SEGMENTS);
    let h = (r.normal_force[0] * 0.01).max(0.1);
    for tri in c0.points.chunks(3) {
        assert_eq!(tri[0], Point3::p(&r.positions[0]));
        for q in &tri[1..] {
            let d = Vector3::new(q.x, q.y, q.z) - r.positions[0];
            assert!((d.z - h).abs() < 1e-12);
            let radial = (d.x * d.x + d.y * d.y).sqrt();
            assert!((radial - 0.5 * h).abs() < 1e-12, "half-angle atan(mu)");
        }
    }
    // The axis: through rho along u.
    let ax = &axis[0];
    assert_eq!(ax.r#type, Marker::LINE_LIST);
    assert_eq!(ax.points.len(), 2);
    assert!((ax.points[0].z + 0.5).abs() < 1e-12 && (ax.points[1].z - 0.5).abs() < 1e-12);
    assert_eq!((ax.points[0].x, ax.points[0].y), (0.01, -0.02));

    // Contact 2 goes to swing, contact 3 loses its leg and the field becomes a
    // translation: DELETEs, once.
    let mut r2 = r;
    r2.in_contact[2] = false;
    r2.has_leg[3] = false;
    r2.screw = Screw::Translation {
        direction: Vector3::z(),
    };
    let a = b.build(stamp, &r2);
    let deletes: Vec<(String, i32)> = a
        .markers
        .iter()
        .filter(|m| m.action == Marker::DELETE)
        .map(|m| (m.ns.clone(), m.id))
        .collect();
    assert_eq!(
        deletes,
        [
            (NS_FORCES.to_string(), 2),
            (NS_CONES.to_string(), 2),
            (NS_TORQUE.to_string(), 3),
            (NS_AXIS.to_string(), 0)
        ]
    );
    let a = b.build(stamp, &r2);
    assert!(a.markers.iter().all(|m| m.action == Marker::ADD));
    assert_eq!(of(&a, NS_FORCES).len(), 2);
    assert_eq!(of(&a, NS_TORQUE).len(), 1);
    // Contact 0 goes to swing: its torque text goes too.
    r2.in_contact[0] = false;
    let a = b.build(stamp, &r2);
    assert!(a
        .markers
        .iter()
        .any(|m| m.ns == NS_TORQUE && m.id == 0 && m.action == Marker::DELETE));
    assert!(of(&a, NS_TORQUE).iter().all(|m| m.action == Marker::DELETE));
    // The markers serialise.
    helicoid_msgs::cdr::to_payload(&a).unwrap();
}

#[test]
fn torque_texts() {
    assert_eq!(torque_text(0.0, false), "τ 0%");
    assert_eq!(torque_text(0.634, false), "τ 63%");
    assert_eq!(torque_text(0.999_999_5, true), "τ LIMIT 100%");
    assert_eq!(torque_text(1.5, true), "τ LIMIT 150%");
    assert_eq!(torque_text(f64::NAN, false), "τ 0%");
}

struct Point3;
impl Point3 {
    fn p(v: &Vector3<f64>) -> helicoid_msgs::geometry_msgs::Point {
        helicoid_msgs::geometry_msgs::Point::new(v.x, v.y, v.z)
    }
}

#[test]
fn log_levels_map_to_rcl_levels() {
    use ros2_client::ros2::LogLevel as L;
    assert_eq!(L::from(LogLevel::Debug) as u8, 10);
    assert_eq!(L::from(LogLevel::Info) as u8, 20);
    assert_eq!(L::from(LogLevel::Warn) as u8, 30);
    assert_eq!(L::from(LogLevel::Error) as u8, 40);
    assert_eq!(L::from(LogLevel::Fatal) as u8, 50);
}

#[test]
fn spawn_rejects_bad_config_and_too_many_contacts() {
    let (_i, o) = triple_buffer::triple_buffer(&TickResult::default());
    let (_si, so) = triple_buffer::triple_buffer(&StatsSnapshot::default());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let bad = RosConfig {
        markers_rate_hz: 0.0,
        domain_id: Some(0),
        ..Default::default()
    };
    match RosOutput::spawn(&bad, &legs(), o, so, None, stop.clone()) {
        Err(RosError::Config(e)) => assert_eq!(e.key, "markers_rate_hz"),
        other => panic!("{other:?}"),
    }
    let (_i, o) = triple_buffer::triple_buffer(&TickResult::default());
    let (_si, so) = triple_buffer::triple_buffer(&StatsSnapshot::default());
    let many: Vec<String> = (0..9).map(|i| format!("l{i}")).collect();
    let ok = RosConfig {
        domain_id: Some(0),
        ..Default::default()
    };
    assert!(matches!(
        RosOutput::spawn(&ok, &many, o, so, None, stop),
        Err(RosError::TooManyContacts(9))
    ));
}

#[test]
fn the_publish_schedule_is_the_documented_table() {
    use super::schedule::{Output, Schedule};
    let start = Instant::now();
    let ms = |t: u64| start + Duration::from_millis(t);
    let due = |s: &mut Schedule<4>, t: u64, fresh: bool, stopping: bool| -> Vec<Output> {
        s.due(ms(t), fresh, stopping).into_iter().flatten().collect()
    };
    // Defaults: every new result, diagnostics at 1 Hz (first after one period), markers
    // at 10 Hz, parameters every 2 ms.
    let mut s = Schedule::new(&RosConfig::default(), start);
    assert_eq!(due(&mut s, 0, false, false), [Output::Parameters, Output::Markers]);
    assert_eq!(due(&mut s, 1, true, false), [Output::FootForces]);
    assert_eq!(due(&mut s, 1, true, false), [Output::FootForces], "every new result");
    assert_eq!(due(&mut s, 2, false, false), [Output::Parameters]);
    assert_eq!(due(&mut s, 100, false, false), [Output::Parameters, Output::Markers]);
    assert_eq!(
        due(&mut s, 1000, false, false),
        [Output::Parameters, Output::Diagnostics, Output::Markers]
    );
    assert_eq!(due(&mut s, 1001, false, true), [Output::FootForces], "the final answer");

    // Decimated: at most publish_rate_hz, only with a new result.
    let cfg = RosConfig {
        publish_rate_hz: Some(100.0),
        ..RosConfig::default()
    };
    let mut s = Schedule::new(&cfg, start);
    let ff = |s: &mut Schedule<4>, t: u64, fresh: bool| due(s, t, fresh, false).contains(&Output::FootForces);
    assert!(!ff(&mut s, 0, false));
    assert!(ff(&mut s, 1, true));
    assert!(!ff(&mut s, 5, true), "within the period");
    assert!(ff(&mut s, 11, true));
    assert!(!ff(&mut s, 40, false), "no new result");
    assert!(ff(&mut s, 41, true), "missed periods are skipped, not burst");
    assert!(!ff(&mut s, 45, true));
}

/// The node's conversion end to end with legs: a hexapod `ContactSet` whose contacts have
/// `Contact.leg = Some(..)` (one without, one in swing with a leg), allocated by the
/// allocator, written into a `TickResult` (`set_allocation`) and a `FootForces`, serialised
/// to CDR and decoded: on the wire every stance contact with a leg carries τ = −Jᵀ F of its
/// own published force, its utilisation max_k |τ_k|/τ_max,k and the flag; the others zeros.
#[test]
fn torques_on_the_wire_are_minus_j_transpose_f() {
    use helicoid::{Contact, ContactSet, Leg};
    use helicoid_qp::{Allocation, Allocator, AllocatorConfig};
    use nalgebra::Matrix3;

    let names = ["lf", "lm", "lh", "rf", "rm", "rh"];
    let feet = [
        (0.25, 0.15),
        (0.0, 0.2),
        (-0.25, 0.15),
        (0.25, -0.15),
        (0.0, -0.2),
        (-0.25, -0.15),
    ];
    let mut set: ContactSet = ContactSet::new();
    for (name, (x, y)) in names.iter().zip(feet) {
        let mut c = Contact::at(name, Vector3::new(x, y, -0.12)).unwrap();
        c.mu = 0.6;
        c.normal_max = 200.0;
        set.push(c).unwrap();
    }
    // Body-frame Jacobians of different shapes (a leg's 3 joints; entries in m).
    let jac = |i: usize| {
        let k = i as f64;
        Matrix3::new(
            0.02 * k,
            -0.12,
            0.05,
            0.10 + 0.01 * k,
            0.03,
            -0.02 * k,
            -0.04,
            0.08,
            0.11 - 0.01 * k,
        )
    };
    // 60 N on each of five stance feet needs 1-7 N·m per joint: leg 0's limit is 4 N·m,
    // which the forces either meet at the limit (torque-aware allocation) or exceed.
    let limits = [4.0, 50.0, 50.0, 50.0, 50.0, 50.0];
    for (i, limit) in limits.iter().enumerate() {
        if i != 2 {
            set.set_leg(i, Some(Leg::new(jac(i), Vector3::repeat(*limit)))).unwrap();
        }
    }
    let mut swing = *set.get(4).unwrap();
    swing.in_contact = false;
    let contacts: Vec<Contact> = set
        .iter()
        .enumerate()
        .map(|(i, c)| if i == 4 { swing } else { *c })
        .collect();
    set.clear();
    for c in contacts {
        set.push(c).unwrap();
    }
    let w = Wrench::new(Vector3::new(15.0, -5.0, 300.0), Vector3::new(1.0, -2.0, 0.5));
    // A budget in iterations, not time: no clock decides the answer (under load a 500 µs
    // budget ran out and the degraded answer missed the limit this test checks).
    let budget = AllocatorConfig {
        iteration_budget: 200,
        ..AllocatorConfig::default()
    };
    let mut alloc: Allocator = Allocator::new(&budget).unwrap();
    let mut a = Allocation::default();
    let report = alloc.allocate(&set, &w, &mut a).unwrap();

    let mut r = TickResult::default();
    r.set_allocation(&set, &a, &report);
    assert_eq!(r.contact_count, 6);
    let leg_names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    let mut f = FootForcesFill::new("base_link", &leg_names);
    f.fill(&r);
    let bytes = helicoid_msgs::cdr::to_payload(f.msg()).unwrap();
    let m: FootForces = helicoid_msgs::cdr::from_payload(&bytes).unwrap();
    assert!(!f.name_mismatch);
    let mut limited = 0;
    for (i, c) in m.contacts.iter().enumerate() {
        let force = Vector3::new(c.force.x, c.force.y, c.force.z);
        assert_eq!(c.has_leg, i != 2, "{i}");
        assert_eq!(c.in_contact, i != 4, "{i}");
        if !(c.in_contact && c.has_leg) {
            assert_eq!(
                (c.joint_torques, c.torque_utilization, c.torque_limited),
                ([0.0; 3], 0.0, false),
                "{i}"
            );
            continue;
        }
        assert!(force.z > 1.0, "{i}: a loaded foot");
        let tau = -(jac(i).transpose() * force);
        for k in 0..3 {
            assert!(
                (c.joint_torques[k] - tau[k]).abs() <= 1e-12 * (1.0 + tau.amax()),
                "{i}/{k}: {c:?} vs {tau}"
            );
        }
        let util = tau.abs().max() / limits[i];
        assert!(
            (c.torque_utilization - util).abs() <= 1e-12,
            "{i}: {} vs {util}",
            c.torque_utilization
        );
        assert_eq!(c.torque_limited, util >= 1.0 - helicoid_qp::TORQUE_ACTIVE_TOL, "{i}");
        limited += c.torque_limited as usize;
    }
    // Leg 0 is at (or, with an allocation that ignores torque limits, beyond) its limit.
    assert!(m.contacts[0].torque_limited, "{:?}", m.contacts[0]);
    assert!(m.contacts[0].torque_utilization >= 1.0 - helicoid_qp::TORQUE_ACTIVE_TOL);
    assert_eq!(limited, 1);
    assert!(m.contacts[1].torque_utilization > 0.0 && m.contacts[1].torque_utilization < 0.5);
}
