//! `RosOutput` end to end inside one process: the publisher thread on its own DDS
//! participant (loopback, a domain no other test uses), a ros2-client subscriber on a
//! second participant, FootForces, DiagnosticArray and /rosout received and checked.

use std::{
    sync::{
        atomic::{AtomicBool, Ordering},
        Arc,
    },
    time::{Duration, Instant},
};

use helicoid::{Name, Screw, Wrench};
use helicoid_msgs::{diagnostic_msgs::DiagnosticArray, FootForces, RosMessage};
use helicoid_node::{
    result::{StatsSnapshot, Status, TickResult},
    ros::{LogLevel, QosConfig, Reliability, RosConfig, RosOutput},
};
use nalgebra::Vector3;
use ros2_client::{
    dds::rustdds::DomainParticipantBuilder, Context, Log, Name as RosName, NodeName, NodeOptions, QosProfile,
};

const DOMAIN: u16 = 171;
const LEGS: [&str; 3] = ["front", "left_hind", "rh"];

fn result(k: u64) -> TickResult {
    let mut r = TickResult {
        tick: k,
        wall_ns: 1_700_000_000_000_000_000 + k as i64,
        input_sequence: 1000 + k,
        input_stamp_ns: 42_000_000_000 + k,
        status: Status::FastPath,
        contact_count: 3,
        residual: Wrench::zero(),
        iterations: 0,
        solve_time_us: 1.5,
        screw: Screw::Helix {
            u: Vector3::x(),
            l: 3.0,
            h: -0.02,
            rho: Vector3::new(0.0, 0.1, 0.2),
        },
        ..TickResult::default()
    };
    for (i, n) in LEGS.iter().enumerate() {
        r.names[i] = Name::new(n).unwrap();
        r.positions[i] = Vector3::new(i as f64, -(i as f64), -0.3);
        r.in_contact[i] = i != 2;
        r.forces[i] = Vector3::new(0.1 * i as f64, 0.0, 50.0 + k as f64);
        r.equilibrating[i] = r.forces[i];
        r.normal_force[i] = r.forces[i].z;
        r.usable_mu[i] = 0.6;
    }
    r
}

#[test]
fn foot_forces_diagnostics_and_rosout_reach_a_ros2_client_subscriber() {
    // The subscriber side first, so that it is discovered while the publisher starts.
    let participant = DomainParticipantBuilder::new(DOMAIN)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .build()
        .unwrap();
    let ctx = Context::from_domain_participant(participant).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/", "roundtrip_listener").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let reliable = QosProfile::subscription_default()
        .reliability_reliable(ros2_client::qos::WhenFull::Fail)
        .history(ros2_client::qos::History::KeepLast { depth: 100 });
    let ff_topic = node
        .create_topic(
            &RosName::new("/", "roundtrip_forces").unwrap(),
            FootForces::type_name(),
            &reliable,
        )
        .unwrap();
    let ff_sub = node
        .create_subscription::<FootForces>(&ff_topic, Some(reliable.clone()))
        .unwrap();
    let diag_topic = node
        .create_topic(
            &RosName::new("/", "diagnostics").unwrap(),
            DiagnosticArray::type_name(),
            &reliable,
        )
        .unwrap();
    let diag_sub = node
        .create_subscription::<DiagnosticArray>(&diag_topic, Some(reliable.clone()))
        .unwrap();
    let rosout_sub = node.create_subscription::<Log>(&ctx.get_rosout_topic(), None).unwrap();

    let cfg = RosConfig {
        domain_id: Some(DOMAIN),
        localhost_only: true,
        node_name: "helicoid_roundtrip".into(),
        foot_forces_topic: "/roundtrip_forces".into(),
        foot_forces_qos: QosConfig {
            reliability: Reliability::Reliable,
            depth: 10,
        },
        publish_rate_hz: Some(200.0),
        diagnostics_rate_hz: 5.0,
        ..RosConfig::default()
    };
    let legs: Vec<String> = LEGS.iter().map(|s| s.to_string()).collect();
    let (mut rin, rout) = triple_buffer::triple_buffer(&TickResult::default());
    let (mut sin, sout) = triple_buffer::triple_buffer(&StatsSnapshot::default());
    let stop = Arc::new(AtomicBool::new(false));
    let ros = RosOutput::spawn(&cfg, &legs, rout, sout, None, Arc::clone(&stop)).unwrap();
    assert_eq!(ros.domain_id(), DOMAIN);

    // Feed results at 1 kHz until the subscriber has what it needs (bounded).
    let start = Instant::now();
    let deadline = start + Duration::from_secs(30);
    let mut k = 0u64;
    let mut forces: Vec<FootForces> = Vec::new();
    let mut diags: Vec<DiagnosticArray> = Vec::new();
    let mut logs: Vec<Log> = Vec::new();
    let mut last_log = start;
    let mut first_forces_after = None;
    while Instant::now() < deadline && (forces.len() < 50 || diags.is_empty() || logs.is_empty()) {
        k += 1;
        rin.write(result(k));
        sin.write(StatsSnapshot {
            ticks: k,
            rate_hz: 1000.0,
            ..Default::default()
        });
        if last_log.elapsed() > Duration::from_millis(300) {
            ros.log(LogLevel::Warn, format!("roundtrip log at tick {k}"));
            last_log = Instant::now();
        }
        while let Ok(Some((m, _))) = ff_sub.take() {
            first_forces_after.get_or_insert(start.elapsed());
            forces.push(m);
        }
        while let Ok(Some((m, _))) = diag_sub.take() {
            diags.push(m);
        }
        while let Ok(Some((m, _))) = rosout_sub.take() {
            logs.push(m);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    eprintln!(
        "first FootForces after {:?}; {} forces, {} diagnostics, {} logs in {:?}",
        first_forces_after,
        forces.len(),
        diags.len(),
        logs.len(),
        start.elapsed()
    );

    // The final message: the loop's last result, with its status.
    let mut last = result(k + 1);
    last.status = Status::InputTimeout;
    rin.write(last);
    stop.store(true, Ordering::Release);
    let logger = ros.logger();
    // Join in the background while reading: the final sample is sent in the thread's
    // last moments.
    let joiner = std::thread::spawn(move || ros.join());
    let until = Instant::now() + Duration::from_secs(5);
    let mut final_seen = false;
    while Instant::now() < until && !final_seen {
        while let Ok(Some((m, _))) = ff_sub.take() {
            eprintln!("after stop: status {} seq {}", m.status, m.input_sequence);
            final_seen |= m.status == FootForces::STATUS_INPUT_TIMEOUT;
            forces.push(m);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    joiner.join().unwrap().unwrap();
    let counts = logger.counts();
    eprintln!("publisher counts: {counts:?}");

    assert!(forces.len() >= 50, "only {} FootForces received", forces.len());
    assert!(!diags.is_empty(), "no DiagnosticArray received");
    assert!(!logs.is_empty(), "no /rosout record received");
    assert!(final_seen, "the final FootForces (input_timeout) was not received");
    assert_eq!(counts.publish_errors, 0);
    // Decimated to 200 Hz while fed at ~1 kHz: far fewer messages than ticks.
    assert!(
        counts.foot_forces < k / 2,
        "{} published for {k} ticks",
        counts.foot_forces
    );

    for m in &forces {
        let seq = m.input_sequence;
        assert!(seq > 1000, "input_sequence {seq}");
        let kk = seq - 1000;
        let want = result(kk);
        assert_eq!(m.header.frame_id, "base_link");
        assert_eq!(m.header.stamp.to_nanos(), want.wall_ns);
        assert_eq!(m.input_stamp.to_nanos() as u64, want.input_stamp_ns);
        assert_eq!(m.contacts.len(), 3);
        assert_eq!(m.screw_magnitude, 3.0);
        assert_eq!(m.screw_pitch, -0.02);
        assert!(!m.screw_translation);
        for (i, c) in m.contacts.iter().enumerate() {
            assert_eq!(c.name, LEGS[i]);
            assert_eq!(c.in_contact, i != 2);
            assert_eq!(c.position.x, i as f64);
            if c.in_contact {
                assert_eq!(c.force.z, 50.0 + kk as f64);
                assert_eq!(c.normal_force, 50.0 + kk as f64);
            } else {
                assert_eq!((c.force.x, c.force.y, c.force.z), (0.0, 0.0, 0.0));
            }
        }
        if m.status != FootForces::STATUS_INPUT_TIMEOUT {
            assert_eq!(m.status, FootForces::STATUS_FAST_PATH);
        }
    }
    let d = diags.last().unwrap();
    let names: Vec<&str> = d.status.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["helicoid: loop", "helicoid: allocator"]);
    assert!(d.status[0].values.iter().any(|kv| kv.key == "ticks"));
    let l = logs
        .iter()
        .find(|l| l.msg.starts_with("roundtrip log"))
        .expect("our log line");
    assert_eq!(l.level, 30);
    assert_eq!(l.name, "helicoid_roundtrip");
    assert!(l.file.ends_with("ros_roundtrip.rs"), "{}", l.file);
}
