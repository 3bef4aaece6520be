//! Publishes a standing hexapod `ContactState` at a fixed rate.
//!
//! ```text
//! cargo run --release -p helicoid-ipc --example publish_contact_state -- \
//!     [--rate HZ (1000)] [--seconds S (5)] [--mass KG (4.4)] \
//!     [--service NAME (helicoid/contact_state)] [--prefix IOX2_PREFIX]
//! ```
//!
//! Six feet at (±0.25, ±0.15, −0.12) and (0, ±0.2, −0.12) m, normals +z, wrench (0, 0, m g).
//! `sequence` counts from 1, `stamp_ns` is CLOCK_MONOTONIC. Ctrl-C stops it cleanly.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use helicoid_ipc::{monotonic_now_ns, ContactState, ContactStatePublisher, ServiceConfig};

struct Args {
    rate: f64,
    seconds: f64,
    mass: f64,
    cfg: ServiceConfig,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        rate: 1000.0,
        seconds: 5.0,
        mass: 4.4,
        cfg: ServiceConfig::contact_state().handle_signals(true),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--rate" => a.rate = value()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--seconds" => a.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--mass" => a.mass = value()?.parse().map_err(|e| format!("--mass: {e}"))?,
            "--service" => a.cfg.service_name = value()?,
            "--prefix" => a.cfg.prefix = Some(value()?),
            "-h" | "--help" => {
                return Err("usage: publish_contact_state [--rate HZ] [--seconds S] [--mass KG] \
                            [--service NAME] [--prefix P]"
                    .into());
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if !(a.rate > 0.0 && a.rate.is_finite()) {
        return Err("--rate must be > 0".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let publisher = match ContactStatePublisher::new(&args.cfg) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("publish_contact_state: {e}");
            return ExitCode::FAILURE;
        }
    };
    let period = Duration::from_secs_f64(1.0 / args.rate);
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(args.seconds.max(0.0));
    let mut state = ContactState::standing_hexapod(args.mass);
    let mut next = start;
    let mut sent = 0u64;
    while Instant::now() < end {
        state.sequence += 1;
        state.stamp_ns = monotonic_now_ns();
        if let Err(e) = publisher.publish(&state) {
            eprintln!("publish_contact_state: {e}");
            return ExitCode::FAILURE;
        }
        sent += 1;
        next += period;
        // Node::wait sleeps and reports SIGINT / SIGTERM (handle_signals is on).
        if !publisher.wait(next.saturating_duration_since(Instant::now())) {
            break;
        }
    }
    eprintln!(
        "publish_contact_state: sent {sent} samples in {:.3} s on {:?}",
        start.elapsed().as_secs_f64(),
        args.cfg.service_name
    );
    ExitCode::SUCCESS
}
