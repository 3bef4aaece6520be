//! Subscribes to `ContactState` and prints every received sample as one JSON line on stdout.
//!
//! ```text
//! cargo run --release -p helicoid-ipc --example echo_contact_state -- \
//!     [--service NAME (helicoid/contact_state)] [--prefix IOX2_PREFIX] \
//!     [--count N (0 = unlimited)] [--seconds S (0 = unlimited)] [--latest] \
//!     [--poll-us US (200)] [--reply-service NAME] [--v2]
//! ```
//!
//! With `--v2` it subscribes to `ContactStateV2` (payload version 2) instead, and each contact's
//! JSON also has `has_normal_range`, `has_leg`, `normal_min`, `normal_max`, `jacobian` (9,
//! row-major) and `torque_max`; `"valid"`/`"error"` are `ContactStateV2::validate`'s.
//!
//! Output, one JSON object per line:
//! * `{"event":"ready",...}` once the subscriber (and reply publisher) exist;
//! * `{"event":"sample",...}` per sample: every field, `"valid"` and `"error"` from
//!   `ContactState::validate`, `"skipped"` (samples `latest()` dropped before this one);
//!   non-finite numbers are printed as `null`;
//! * `{"event":"done",...}` with the counters at exit (count or time reached, SIGINT/SIGTERM).
//!
//! By default every queued sample is printed in order (`next_sample()`); `--latest` prints only the
//! newest one per poll (`latest()`), as the 1 kHz node does.
//!
//! With `--reply-service NAME` it also publishes, per sample, a `ForceSetpoints` on NAME built by
//! a *trivial* rule (this is a test fixture, not the allocator): the wrench force split equally
//! over the feet in stance; `normal_force` = F·n̂; `utilization` = |F_t| / (μ F_n) with μ the
//! override or 1; residuals = achieved − desired; status 0 (fast_path) for a valid input and 6
//! (rejected_input, zero forces) otherwise; markers `iterations` = sequence mod 65536 and
//! `solve_time_us` = sequence / 4.

use std::fmt::Write as _;
use std::io::Write as _;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use helicoid_ipc::{
    age_ns, monotonic_now_ns, ContactSample, ContactState, ContactStateSubscriber, ContactStateV2,
    ContactStateV2Subscriber, ForceSetpoints, ForceSetpointsPublisher, IpcError, LatestSubscriber, Payload,
    ReceiveStats, ServiceConfig, Status, MAX_CONTACTS,
};

/// Prints every received ContactState as one JSON line.
#[derive(clap::Parser)]
struct Cli {
    /// Service to subscribe to.
    #[arg(long, default_value = "helicoid/contact_state")]
    service: String,
    /// iceoryx2 prefix (`config.global.prefix`).
    #[arg(long)]
    prefix: Option<String>,
    /// Stop after this many samples (0 = unlimited).
    #[arg(long, default_value_t = 0)]
    count: u64,
    /// Stop after this many seconds (0 = unlimited).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
    /// Print only the newest sample per poll (`latest()`), as the node does.
    #[arg(long)]
    latest: bool,
    /// Poll period, µs.
    #[arg(long = "poll-us", default_value_t = 200)]
    poll_us: u64,
    /// Also publish a trivial ForceSetpoints reply per sample on this service.
    #[arg(long = "reply-service")]
    reply_service: Option<String>,
    /// Subscribe to ContactStateV2 (payload version 2) instead of ContactState.
    #[arg(long)]
    v2: bool,
}

fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        let _ = write!(out, "{v:?}");
    } else {
        out.push_str("null");
    }
}

fn vec3(out: &mut String, v: &[f64; 3]) {
    out.push('[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        num(out, *x);
    }
    out.push(']');
}

fn json_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn sample_json(s: &ContactState, skipped: u32) -> String {
    let mut o = String::with_capacity(2048);
    let _ = write!(
        o,
        "{{\"event\":\"sample\",\"version\":{},\"contact_count\":{},\"sequence\":{},\"stamp_ns\":{},\"age_ns\":{},\"wrench_force\":",
        s.version,
        s.contact_count,
        s.sequence,
        s.stamp_ns,
        age_ns(s.stamp_ns)
    );
    vec3(&mut o, &s.wrench_force);
    o.push_str(",\"wrench_torque\":");
    vec3(&mut o, &s.wrench_torque);
    o.push_str(",\"contacts\":[");
    for (i, c) in s.active_contacts().iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"position\":");
        vec3(&mut o, &c.position);
        o.push_str(",\"normal\":");
        vec3(&mut o, &c.normal);
        let _ = write!(o, ",\"in_contact\":{},\"has_mu\":{},\"mu\":", c.in_contact, c.has_mu);
        num(&mut o, c.mu);
        o.push('}');
    }
    o.push(']');
    match s.validate() {
        Ok(()) => o.push_str(",\"valid\":true,\"error\":null"),
        Err(e) => {
            o.push_str(",\"valid\":false,\"error\":");
            json_str(&mut o, &e.to_string());
        }
    }
    let _ = write!(o, ",\"skipped\":{skipped}}}");
    o
}

/// The version-2 sample as JSON: the v1 fields of each contact plus its v2 fields, and
/// `ContactStateV2::validate`'s verdict.
fn sample_json_v2(s: &ContactStateV2, skipped: u32) -> String {
    let v1 = project(s);
    let base = sample_json(&v1, skipped);
    // Rebuild the contacts with the v2 fields (the v1 projection's JSON gives the header).
    let head_end = base.find(",\"contacts\":[").unwrap_or(base.len());
    let mut o = String::with_capacity(4096);
    o.push_str(&base[..head_end]);
    o.push_str(",\"contacts\":[");
    for (i, c) in s.active_contacts().iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"position\":");
        vec3(&mut o, &c.position);
        o.push_str(",\"normal\":");
        vec3(&mut o, &c.normal);
        let _ = write!(
            o,
            ",\"in_contact\":{},\"has_mu\":{},\"has_normal_range\":{},\"has_leg\":{},\"mu\":",
            c.in_contact, c.has_mu, c.has_normal_range, c.has_leg
        );
        num(&mut o, c.mu);
        o.push_str(",\"normal_min\":");
        num(&mut o, c.normal_min);
        o.push_str(",\"normal_max\":");
        num(&mut o, c.normal_max);
        o.push_str(",\"jacobian\":[");
        for (k, x) in c.jacobian.iter().enumerate() {
            if k > 0 {
                o.push(',');
            }
            num(&mut o, *x);
        }
        o.push_str("],\"torque_max\":");
        vec3(&mut o, &c.torque_max);
        o.push('}');
    }
    o.push(']');
    match s.validate() {
        Ok(()) => o.push_str(",\"valid\":true,\"error\":null"),
        Err(e) => {
            o.push_str(",\"valid\":false,\"error\":");
            json_str(&mut o, &e.to_string());
        }
    }
    let _ = write!(o, ",\"skipped\":{skipped}}}");
    o
}

/// The version-1 view of a version-2 sample (ranges and legs dropped; `version` kept).
fn project(s: &ContactStateV2) -> ContactState {
    let mut v1 = ContactState {
        version: s.version,
        contact_count: s.contact_count,
        sequence: s.sequence,
        stamp_ns: s.stamp_ns,
        wrench_force: s.wrench_force,
        wrench_torque: s.wrench_torque,
        ..ContactState::default()
    };
    for (d, c) in v1.contacts.iter_mut().zip(s.contacts.iter()) {
        *d = ContactSample {
            position: c.position,
            normal: c.normal,
            in_contact: c.in_contact,
            has_mu: c.has_mu,
            _pad: [0; 6],
            mu: c.mu,
        };
    }
    v1
}

/// What the echo needs of a payload.
trait Echo: Payload {
    fn json(&self, skipped: u32) -> String;
    fn reply(&self) -> ForceSetpoints;
}

impl Echo for ContactState {
    fn json(&self, skipped: u32) -> String {
        sample_json(self, skipped)
    }
    fn reply(&self) -> ForceSetpoints {
        reply_for(self, self.validate().is_ok())
    }
}

impl Echo for ContactStateV2 {
    fn json(&self, skipped: u32) -> String {
        sample_json_v2(self, skipped)
    }
    /// The v1 rule on the projection, the status from the v2 validation.
    fn reply(&self) -> ForceSetpoints {
        reply_for(&project(self), self.validate().is_ok())
    }
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The fixture's trivial reply (see the module docs).
fn reply_for(s: &ContactState, valid: bool) -> ForceSetpoints {
    let mut out = ForceSetpoints {
        contact_count: s.contact_count.min(MAX_CONTACTS as u32),
        input_sequence: s.sequence,
        input_stamp_ns: s.stamp_ns,
        iterations: (s.sequence % 65536) as u32,
        solve_time_us: s.sequence as f64 / 4.0,
        ..ForceSetpoints::default()
    };
    if !valid {
        out.set_status(Status::RejectedInput);
        out.stamp_ns = monotonic_now_ns();
        return out;
    }
    out.set_status(Status::FastPath);
    let contacts = s.active_contacts();
    let n = contacts.iter().filter(|c| c.is_in_contact()).count();
    let mut total_f = [0.0; 3];
    let mut total_t = [0.0; 3];
    for (i, c) in contacts.iter().enumerate() {
        out.in_contact[i] = c.in_contact;
        if !c.is_in_contact() || n == 0 {
            continue;
        }
        let f = s.wrench_force.map(|q| q / n as f64);
        let norm = dot(&c.normal, &c.normal).sqrt();
        let nh = c.normal.map(|x| x / norm);
        let fn_ = dot(&f, &nh);
        let ft = [f[0] - fn_ * nh[0], f[1] - fn_ * nh[1], f[2] - fn_ * nh[2]];
        let mu = c.mu_override().unwrap_or(1.0);
        out.forces[i] = f;
        out.normal_force[i] = fn_;
        out.utilization[i] = dot(&ft, &ft).sqrt() / (mu * fn_);
        let t = cross(&c.position, &f);
        for k in 0..3 {
            total_f[k] += f[k];
            total_t[k] += t[k];
        }
    }
    for k in 0..3 {
        out.residual_force[k] = total_f[k] - s.wrench_force[k];
        out.residual_torque[k] = total_t[k] - s.wrench_torque[k];
    }
    out.stamp_ns = monotonic_now_ns();
    out
}

fn main() -> ExitCode {
    let args: Cli = clap::Parser::parse();
    let mut cfg = ServiceConfig::contact_state()
        .handle_signals(true)
        .service_name(&args.service);
    cfg.prefix = args.prefix.clone();
    let code: Result<ExitCode, IpcError> = if args.v2 {
        ContactStateV2Subscriber::new(&cfg).map(|mut s| echo(&args, &cfg, &mut *s))
    } else {
        ContactStateSubscriber::new(&cfg).map(|mut s| echo(&args, &cfg, &mut *s))
    };
    code.unwrap_or_else(|e| {
        eprintln!("echo_contact_state: {e}");
        ExitCode::FAILURE
    })
}

fn echo<T: Echo>(args: &Cli, cfg: &ServiceConfig, sub: &mut LatestSubscriber<T>) -> ExitCode {
    let reply = match &args.reply_service {
        None => None,
        Some(name) => {
            let cfg = ServiceConfig {
                service_name: name.clone(),
                ..cfg.clone()
            };
            match ForceSetpointsPublisher::new(&cfg) {
                Ok(p) => Some(p),
                Err(e) => {
                    eprintln!("echo_contact_state: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    };

    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut ready = String::new();
    ready.push_str("{\"event\":\"ready\",\"service\":");
    json_str(&mut ready, &cfg.service_name);
    ready.push_str(",\"prefix\":");
    match &cfg.prefix {
        Some(p) => json_str(&mut ready, p),
        None => ready.push_str("null"),
    }
    let _ = write!(ready, ",\"pid\":{}}}", std::process::id());
    if writeln!(out, "{ready}").and_then(|_| out.flush()).is_err() {
        return ExitCode::FAILURE;
    }

    let start = Instant::now();
    let deadline = (args.seconds > 0.0).then(|| start + Duration::from_secs_f64(args.seconds));
    let mut printed = 0u64;
    let mut reason = "count";
    'outer: loop {
        loop {
            let got = if args.latest { sub.latest() } else { sub.next_sample() };
            let sample = match got {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(e) => {
                    eprintln!("echo_contact_state: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let skipped = if args.latest { sub.stats().last_skipped } else { 0 };
            if let Some(p) = &reply {
                if let Err(e) = p.publish(&sample.reply()) {
                    eprintln!("echo_contact_state: reply: {e}");
                }
            }
            if writeln!(out, "{}", sample.json(skipped))
                .and_then(|_| out.flush())
                .is_err()
            {
                reason = "stdout closed";
                break 'outer;
            }
            printed += 1;
            if args.count > 0 && printed >= args.count {
                break 'outer;
            }
        }
        if deadline.is_some_and(|d| Instant::now() >= d) {
            reason = "seconds";
            break;
        }
        if !sub.wait(Duration::from_micros(args.poll_us)) {
            reason = "signal";
            break;
        }
    }
    let st: ReceiveStats = sub.stats();
    let _ = writeln!(
        out,
        "{{\"event\":\"done\",\"reason\":\"{reason}\",\"printed\":{printed},\"received\":{},\"skipped\":{},\"sequence_gaps\":{}}}",
        st.received, st.skipped, st.sequence_gaps
    );
    let _ = out.flush();
    ExitCode::SUCCESS
}
