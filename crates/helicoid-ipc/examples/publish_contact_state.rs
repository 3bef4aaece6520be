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

/// Publishes a standing hexapod ContactState at a fixed rate.
#[derive(clap::Parser)]
struct Cli {
    /// Rate, Hz (> 0).
    #[arg(long, default_value_t = 1000.0, value_parser = positive)]
    rate: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Robot mass, kg (the wrench is m g upwards).
    #[arg(long, default_value_t = 4.4)]
    mass: f64,
    /// Service to publish on.
    #[arg(long, default_value = "helicoid/contact_state")]
    service: String,
    /// iceoryx2 prefix (`config.global.prefix`).
    #[arg(long)]
    prefix: Option<String>,
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        Ok(_) => Err("must be > 0".into()),
        Err(e) => Err(e.to_string()),
    }
}

fn main() -> ExitCode {
    let args: Cli = clap::Parser::parse();
    let mut cfg = ServiceConfig::contact_state()
        .handle_signals(true)
        .service_name(&args.service);
    cfg.prefix = args.prefix.clone();
    let publisher = match ContactStatePublisher::new(&cfg) {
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
        cfg.service_name
    );
    ExitCode::SUCCESS
}
