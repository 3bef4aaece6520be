//! Soak-test input for `helicoid run`: a synthetic hexapod publishing `ContactState` at a
//! steady rate, cycling through gaits, slopes, friction and wrenches, with faults injected
//! at a low rate; it also watches the node's iceoryx2 output mirror (`ForceSetpoints`).
//!
//! ```text
//! cargo run --release -p helicoid-node --example soak_publisher -- --prefix P \
//!     [--rate HZ (1000)] [--seconds S (until SIGINT/SIGTERM)] [--mass KG (20)] \
//!     [--seed N (1)] [--fault-period-s S (5)] [--fault-gap-ms MS (5)] \
//!     [--start-delay-s S (1)] [--window-s S (60)] [--report FILE] [--windows FILE]
//! ```
//!
//! **Input.** Six feet in the order of `config/hexapod.yaml` (lf, lm, lr, rf, rm, rr), one
//! sample per period on absolute deadlines (`clock_nanosleep`, missed periods skipped and
//! counted). A 25.3 s programme repeats: stand on six feet (3 s, configured μ), tripod
//! alternation (5 s, 300 ms half cycles with 30 ms on six feet), ripple (5 s, four feet,
//! swing pairs change every 250 ms), wave (5 s, five feet, 200 ms per swing leg), slope
//! (4 s: six feet, then tripod, per-foot μ 0.45–0.6), ice (3 s, middle feet on μ 0.1), two
//! diagonal feet (0.3 s, rank-deficient: degraded). The ground is a plane whose tilt rises to
//! 15° and whose direction turns once a minute, with ±3° per-foot unevenness; outside the
//! stand phase every foot carries a μ override varying in [0.35, 0.9]. The wrench is the
//! weight (±15 %) plus sinusoidal longitudinal/lateral pushes (0.15/0.2 m g) and roll, pitch
//! and yaw torques; every 9 s a 0.9 m g lateral shove for 400 ms asks for more than any cone
//! allows (degraded).
//!
//! **Faults**, one every `--fault-period-s` on average (uniform in 0.5–1.5 ×), kinds in turn:
//! NaN in the wrench, ∞ in a foot position, unknown version, wrong contact count, μ override
//! 20, stamp 20 ms in the future (these six are *invalid*: the node must count each in
//! "rejected samples"), a repeated sequence number and a stamp 80 ms old (*stale*: "stale
//! samples"), a pause of 80–200 ms (longer than the 50 ms input timeout: `input_timeout`) and a
//! pause followed by a sequence starting again at 1 ("publisher restarts"). Each invalid or
//! stale sample is sent alone between two `--fault-gap-ms` gaps, so that the node, which reads
//! only the newest sample per tick, sees it.
//!
//! **Mirror.** Every period it drains the node's `helicoid/foot_forces` (`ForceSetpoints`,
//! whose `stamp_ns` is the time the tick read its input, a few µs after its wake-up). From the
//! first 2000 stamps it finds the phase
//! of the node's deadline grid (the node's deadlines are start + k·period): the densest 1/1000
//! period bin of stamp mod period, walked back to the first empty bin. Then per output: wake-up
//! lateness ≈ (stamp − phase) mod period (unambiguous below 0.9 period, so the lateness
//! percentiles saturate there: a later wake-up is recorded as 0 and counted in
//! `late_ge_0_9_period`; biased low by the smallest lateness in the calibration, ~1–3 µs),
//! its grid index (so that first to last output spans exactly ticks + overruns periods, and
//! received + missing = those periods), status, allocation time and input age.
//! Publishing starts `--start-delay-s` after the first output is seen (the node's `no_input`
//! path), or after 60 s without one. Start it before the node to see the node's first tick;
//! stop the node first to see its last.
//!
//! **Output.** `--windows FILE`: one JSON line per `--window-s` (publisher clock): samples and
//! faults sent, mirror outputs received and missing (grid periods without an output: node
//! overruns plus mirror losses), status mix, lateness / allocation / input-age p50, p99,
//! p99.9, max (µs). `--report FILE` (and one line on stderr) at exit: samples sent by stance,
//! gait phase, beyond the cones and with μ overrides; `faults` (carried out: per kind,
//! invalid, stale, restarts, pauses, silent ms, stalls (valid samples further apart than the
//! input timeout outside a pause: this process ran late) and their ms, the `input_timeout`
//! ticks the pauses and stalls should cause) and `faults_before_node_stop` (the same for
//! faults over before the node's last output: what the node must have counted); `rejected_runs` (runs of `rejected_input` on the
//! mirror, those no invalid sample explains, invalid samples with no run seen); publisher
//! wake-up lateness and skipped periods; mirror totals. Exit 0 on SIGINT/SIGTERM or after
//! `--seconds`, 1 on an iceoryx2 setup error, 2 on bad arguments.

use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[path = "../tests/common/soak_programme.rs"]
mod programme;

use helicoid_ipc::{monotonic_now_ns, ContactState, ContactStatePublisher, ForceSetpointsSubscriber, ServiceConfig};
use helicoid_node::result::Status;
use helicoid_node::rt::sleep_until_ns;
use helicoid_node::stats::Histogram;
use programme::{generate, PHASES};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde_json::{json, Value};

/// The node's `control.input_timeout_ms` (config/hexapod.yaml), for the expected
/// `input_timeout` ticks of a pause.
const INPUT_TIMEOUT_MS: f64 = 50.0;

/// Soak-test input for `helicoid run` (see the module documentation).
#[derive(clap::Parser)]
struct Args {
    /// Samples per second, in (0, 10000].
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Stop after this long, s (default: at SIGINT/SIGTERM).
    #[arg(long)]
    seconds: Option<f64>,
    /// Robot mass, kg.
    #[arg(long, default_value_t = 20.0)]
    mass: f64,
    /// Seed of the fault times and pause lengths.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Mean time between faults, s.
    #[arg(long = "fault-period-s", default_value_t = 5.0)]
    fault_period_s: f64,
    /// Gap before and after each invalid or stale sample, ms.
    #[arg(long = "fault-gap-ms", default_value_t = 5.0)]
    fault_gap_ms: f64,
    /// Publishing starts this long after the node's first output, s.
    #[arg(long = "start-delay-s", default_value_t = 1.0)]
    start_delay_s: f64,
    /// Length of one `--windows` line, s.
    #[arg(long = "window-s", default_value_t = 60.0)]
    window_s: f64,
    /// Final report (JSON).
    #[arg(long)]
    report: Option<PathBuf>,
    /// One JSON line per window.
    #[arg(long)]
    windows: Option<PathBuf>,
    /// iceoryx2 prefix (`config.global.prefix`).
    #[arg(long)]
    prefix: Option<String>,
}

fn parse() -> Result<Args, String> {
    let a: Args = clap::Parser::parse();
    let positive = |v: f64| v > 0.0 && v.is_finite();
    if !(positive(a.rate) && a.rate <= 10_000.0) {
        return Err("--rate must be in (0, 10000]".into());
    }
    if !(positive(a.mass) && positive(a.fault_period_s) && positive(a.window_s)) {
        return Err("--mass, --fault-period-s and --window-s must be > 0".into());
    }
    if !(a.fault_gap_ms >= 0.0 && a.start_delay_s >= 0.0 && a.seconds.is_none_or(|s| s >= 0.0)) {
        return Err("--fault-gap-ms, --start-delay-s and --seconds must be >= 0".into());
    }
    Ok(a)
}

// ---------------------------------------------------------------------------------------------
// Faults
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Fault {
    Nan,
    Inf,
    BadVersion,
    BadCount,
    BadMu,
    FutureStamp,
    Repeat,
    OldStamp,
    Pause,
    Restart,
}

impl Fault {
    const ALL: [Fault; 10] = [
        Fault::Nan,
        Fault::Inf,
        Fault::BadVersion,
        Fault::BadCount,
        Fault::BadMu,
        Fault::FutureStamp,
        Fault::Repeat,
        Fault::OldStamp,
        Fault::Pause,
        Fault::Restart,
    ];
    fn name(self) -> &'static str {
        match self {
            Fault::Nan => "nan",
            Fault::Inf => "inf",
            Fault::BadVersion => "bad_version",
            Fault::BadCount => "bad_count",
            Fault::BadMu => "bad_mu",
            Fault::FutureStamp => "future_stamp",
            Fault::Repeat => "repeated_sequence",
            Fault::OldStamp => "old_stamp",
            Fault::Pause => "pause",
            Fault::Restart => "restart",
        }
    }
    fn invalid(self) -> bool {
        matches!(
            self,
            Fault::Nan | Fault::Inf | Fault::BadVersion | Fault::BadCount | Fault::BadMu | Fault::FutureStamp
        )
    }
    fn stale(self) -> bool {
        matches!(self, Fault::Repeat | Fault::OldStamp)
    }
}

/// What the publisher does this period.
enum Mode {
    Normal,
    /// Publish nothing until `until`; then send `then` (if any) and gap again.
    Gap {
        until: u64,
        then: Option<Fault>,
    },
    /// Publish nothing until `until`; then (restart) begin the sequence again. `since`:
    /// when the last sample before the pause was sent.
    Pause {
        until: u64,
        since: u64,
        restart: bool,
    },
}

/// A fault carried out: its kind, when its effect on the node is over (the gap after an
/// invalid or stale sample, or the resumption after a pause) and, for pauses, how long
/// no sample was sent (ns).
#[derive(Clone, Copy)]
struct Event {
    kind: Fault,
    start_ns: u64,
    end_ns: u64,
    silent_ns: u64,
}

/// A silence nobody planned: two valid samples further apart than the input timeout
/// outside a pause (this process was not run in time: a loaded machine). The node takes it
/// for a dead publisher as it does a pause, so its `input_timeout` ticks count it too. (In
/// the totals before the node's stop, also the part of a pause that the stop cut short.)
#[derive(Clone, Copy)]
struct Stall {
    start_ns: u64,
    end_ns: u64,
}

/// Totals over a list of fault events and stalls: counts per kind, invalid, stale,
/// restarts, pauses, stalls and the `input_timeout` ticks the pauses and stalls should
/// cause at `rate` Hz with a `timeout_ms` input timeout.
fn fault_summary(events: &[Event], stalls: &[Stall], rate: f64, timeout_ms: f64) -> Value {
    let mut per = [0u64; 10];
    let mut silent_ms = 0.0;
    let mut expected = 0.0;
    let beyond_timeout = |ms: f64| (ms - timeout_ms).max(0.0) * rate / 1e3;
    for e in events {
        per[e.kind as usize] += 1;
        if matches!(e.kind, Fault::Pause | Fault::Restart) {
            let ms = e.silent_ns as f64 / 1e6;
            silent_ms += ms;
            expected += beyond_timeout(ms);
        }
    }
    let mut stall_ms = 0.0;
    for s in stalls {
        let ms = (s.end_ns - s.start_ns) as f64 / 1e6;
        stall_ms += ms;
        expected += beyond_timeout(ms);
    }
    let sum = |f: fn(Fault) -> bool| {
        Fault::ALL
            .iter()
            .filter(|k| f(**k))
            .map(|k| per[*k as usize])
            .sum::<u64>()
    };
    json!({
        "by_kind": Value::Object(Fault::ALL.iter().map(|f| (f.name().to_string(), json!(per[*f as usize]))).collect()),
        "invalid": sum(Fault::invalid),
        "stale": sum(Fault::stale),
        "restarts": per[Fault::Restart as usize],
        "pauses": per[Fault::Pause as usize] + per[Fault::Restart as usize],
        "silent_ms": silent_ms,
        "stalls": stalls.len(),
        "stall_ms": stall_ms,
        "expected_input_timeout_ticks": expected.round(),
    })
}

// ---------------------------------------------------------------------------------------------
// The mirror monitor
// ---------------------------------------------------------------------------------------------

const CALIBRATION: usize = 2000;
const PHASE_BINS: u64 = 1000;

#[derive(Clone)]
struct Window {
    received: u64,
    missing: u64,
    /// Missing periods just before an `input_timeout` output (node overruns or mirror losses
    /// inside a pause).
    missing_in_timeout: u64,
    /// Outputs woken 0.9 period late or more (recorded as lateness 0; see `locate`).
    late_wrapped: u64,
    status: [u64; 8],
    lateness: Histogram,
    solve: Histogram,
    age: Histogram,
}

impl Window {
    fn new() -> Self {
        Window {
            received: 0,
            missing: 0,
            missing_in_timeout: 0,
            late_wrapped: 0,
            status: [0; 8],
            lateness: Histogram::new(),
            solve: Histogram::new(),
            age: Histogram::new(),
        }
    }
    fn json(&self) -> Value {
        json!({
            "received": self.received,
            "missing": self.missing,
            "missing_in_timeout": self.missing_in_timeout,
            "late_ge_0_9_period": self.late_wrapped,
            "status": status_map(&self.status),
            "lateness_us": self.lateness.summary_us(),
            "solve_us": self.solve.summary_us(),
            "input_age_us": self.age.summary_us(),
        })
    }
}

fn status_map(c: &[u64; 8]) -> Value {
    Value::Object(
        Status::ALL
            .iter()
            .zip(c)
            .map(|(s, v)| (s.as_str().to_string(), json!(v)))
            .collect(),
    )
}

struct Mirror {
    sub: ForceSetpointsSubscriber,
    period: u64,
    calib: Vec<u64>,
    phase: Option<u64>,
    first_stamp: Option<u64>,
    last_stamp: u64,
    last_idx: Option<u64>,
    received: u64,
    errors: u64,
    total: Window,
    window: Window,
    last_status: u32,
    /// Stamps of the outputs that began a run of `rejected_input` (at most EPISODES kept).
    rejected_starts: Vec<u64>,
}

const EPISODES: usize = 65536;

impl Mirror {
    /// Grid index and wake-up lateness (ns) of an output stamp. Lateness is measured from
    /// the estimated phase less a tenth of a period, so that a stamp slightly before the
    /// estimate (a lateness smaller than any in the calibration) reads as 0, not as a
    /// period; unambiguous up to 0.9 periods.
    fn locate(&self, stamp: u64) -> (u64, u64) {
        let margin = self.period / 10;
        let shifted = stamp + margin + self.period - self.phase.unwrap_or(0);
        (shifted / self.period, (shifted % self.period).saturating_sub(margin))
    }

    /// Takes every queued output. Returns the number taken.
    fn drain(&mut self) -> u64 {
        let mut n = 0;
        loop {
            let out = match self.sub.next_sample() {
                Ok(Some(o)) => o,
                Ok(None) => break,
                Err(_) => {
                    self.errors += 1;
                    break;
                }
            };
            n += 1;
            self.received += 1;
            let rejected = Status::RejectedInput as u32;
            if out.status == rejected && self.last_status != rejected && self.rejected_starts.len() < EPISODES {
                self.rejected_starts.push(out.stamp_ns);
            }
            self.last_status = out.status;
            self.first_stamp.get_or_insert(out.stamp_ns);
            self.last_stamp = out.stamp_ns;
            let st = (out.status as usize).min(7);
            for w in [&mut self.total, &mut self.window] {
                w.received += 1;
                w.status[st] += 1;
                if out.status != Status::NoInput as u32 && out.input_stamp_ns > 0 {
                    w.age.record(out.stamp_ns.saturating_sub(out.input_stamp_ns));
                }
                if out.iterations > 0 || out.solve_time_us > 0.0 {
                    w.solve.record((out.solve_time_us * 1e3) as u64);
                }
            }
            match self.phase {
                None => {
                    self.calib.push(out.stamp_ns);
                    if self.calib.len() >= CALIBRATION {
                        self.calibrate();
                    }
                }
                Some(_) => self.account(out.stamp_ns, out.status == Status::InputTimeout as u32),
            }
        }
        n
    }

    /// The phase of the node's deadline grid: the densest bin of stamp mod period, walked
    /// back to the first empty bin (the smallest lateness).
    fn calibrate(&mut self) {
        let bin = (self.period / PHASE_BINS).max(1);
        let bins = self.period.div_ceil(bin) as usize;
        let mut counts = vec![0u32; bins];
        for s in &self.calib {
            counts[((s % self.period) / bin) as usize] += 1;
        }
        let mode = (0..bins).max_by_key(|&i| counts[i]).unwrap_or(0);
        let mut start = mode;
        for _ in 0..bins / 10 {
            let prev = (start + bins - 1) % bins;
            if counts[prev] == 0 {
                break;
            }
            start = prev;
        }
        self.phase = Some(start as u64 * bin);
        // Account for the calibration outputs now that the grid is known.
        self.last_idx = None;
        for s in std::mem::take(&mut self.calib) {
            self.account(s, false);
        }
    }

    /// Places one output stamped `stamp` on the grid: its lateness, and the periods
    /// missing since the previous output (counted as in an input timeout if `in_timeout`).
    fn account(&mut self, stamp: u64, in_timeout: bool) {
        let (idx, late) = self.locate(stamp);
        let missing = self.last_idx.map_or(0, |p| idx.saturating_sub(p + 1));
        // Same slot as the previous output: that one woke 0.9 period late or more,
        // was put one slot ahead and counted a missing period that was not.
        let wrapped = self.last_idx == Some(idx);
        self.last_idx = Some(idx);
        for w in [&mut self.total, &mut self.window] {
            w.lateness.record(late);
            w.missing += missing;
            if wrapped {
                w.missing = w.missing.saturating_sub(1);
                w.late_wrapped += 1;
            }
            if in_timeout {
                w.missing_in_timeout += missing;
            }
        }
    }

    fn json(&self) -> Value {
        let periods = match (self.first_stamp, self.last_idx) {
            (Some(f), Some(l)) => Some(l + 1 - self.locate(f).0),
            _ => None,
        };
        json!({
            "received": self.received,
            "receive_errors": self.errors,
            "first_stamp_ns": self.first_stamp,
            "last_stamp_ns": self.last_stamp,
            "span_s": self.first_stamp.map(|f| (self.last_stamp - f) as f64 / 1e9),
            "grid_phase_ns": self.phase,
            "grid_periods": periods,
            "totals": self.total.json(),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// The loop
// ---------------------------------------------------------------------------------------------

#[derive(Default)]
struct Counts {
    published: u64,
    valid: u64,
    publish_errors: u64,
    faults: [u64; 10],
    stance: [u64; 7],
    phases: [u64; 7],
    beyond_cones: u64,
    mu_override: u64,
    skipped_periods: u64,
}

impl Counts {
    fn faults_json(&self) -> Value {
        Value::Object(
            Fault::ALL
                .iter()
                .map(|f| (f.name().to_string(), json!(self.faults[*f as usize])))
                .collect(),
        )
    }
}

fn corrupt(kind: Fault, s: &mut ContactState, now: u64) {
    match kind {
        Fault::Nan => s.wrench_force[1] = f64::NAN,
        Fault::Inf => s.contacts[2].position[0] = f64::INFINITY,
        Fault::BadVersion => s.version = 99,
        Fault::BadCount => s.contact_count = 5,
        Fault::BadMu => {
            for c in s.contacts.iter_mut().take(6) {
                c.has_mu = 1;
                c.mu = 20.0;
            }
        }
        Fault::FutureStamp => s.stamp_ns = now + 20_000_000,
        Fault::OldStamp => s.stamp_ns = now.saturating_sub(80_000_000),
        Fault::Repeat | Fault::Pause | Fault::Restart => {}
    }
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            eprintln!("soak_publisher: signal handler: {e}");
            return ExitCode::FAILURE;
        }
    }
    let with_prefix = |c: ServiceConfig| match &args.prefix {
        Some(p) => c.prefix(p.clone()),
        None => c,
    };
    let (publisher, sub) = match (
        ContactStatePublisher::new(&with_prefix(ServiceConfig::contact_state())),
        ForceSetpointsSubscriber::new(&with_prefix(ServiceConfig::foot_forces())),
    ) {
        (Ok(p), Ok(s)) => (p, s),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("soak_publisher: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut windows = match args.windows.as_ref().map(File::create).transpose() {
        Ok(w) => w,
        Err(e) => {
            eprintln!("soak_publisher: --windows: {e}");
            return ExitCode::FAILURE;
        }
    };

    let period = (1e9 / args.rate).round() as u64;
    let mut mirror = Mirror {
        sub,
        period,
        calib: Vec::with_capacity(CALIBRATION),
        phase: None,
        first_stamp: None,
        last_stamp: 0,
        last_idx: None,
        received: 0,
        errors: 0,
        total: Window::new(),
        window: Window::new(),
        last_status: 5,
        rejected_starts: Vec::with_capacity(EPISODES),
    };
    // Deterministic faults for a given seed: a named portable generator.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(args.seed);
    let mut counts = Counts::default();
    let mut win_counts = Counts::default();
    let mut late = Histogram::new();
    let launch = monotonic_now_ns();
    let end = args.seconds.map(|s| launch + (s * 1e9) as u64);
    let window_ns = (args.window_s * 1e9) as u64;
    let gap_ns = (args.fault_gap_ms * 1e6) as u64;
    let fault_period_ns = args.fault_period_s * 1e9;
    let mut publish_from: Option<u64> = None;
    let mut next_window = launch + window_ns;
    let mut next_fault = 0u64;
    let mut fault_turn = 0usize;
    let mut mode = Mode::Normal;
    let mut state = ContactState::standing_hexapod(args.mass);
    let mut seq = 0u64;
    let mut last_sent = 0u64;
    let mut last_valid: Option<u64> = None;
    let mut events: Vec<Event> = Vec::with_capacity(4096);
    let mut stalls: Vec<Stall> = Vec::with_capacity(256);
    let timeout_ns = (INPUT_TIMEOUT_MS * 1e6) as u64;
    let mut deadline = launch + period;

    loop {
        sleep_until_ns(deadline);
        let now = monotonic_now_ns();
        late.record(now.saturating_sub(deadline));
        mirror.drain();
        if now >= next_window {
            let line = json!({
                "t_s": (now - launch) as f64 / 1e9,
                "published": win_counts.published,
                "faults": win_counts.faults_json(),
                "mirror": mirror.window.json(),
            });
            if let Some(w) = windows.as_mut() {
                let _ = writeln!(w, "{line}").and_then(|()| w.flush());
            }
            mirror.window = Window::new();
            win_counts = Counts::default();
            next_window += window_ns;
        }
        if stop.load(Ordering::Relaxed) || end.is_some_and(|e| now >= e) {
            break;
        }

        // Start once the node is ticking (its first output seen) plus the delay.
        if publish_from.is_none() && (mirror.first_stamp.is_some() || now >= launch + 60_000_000_000) {
            let start = now + (args.start_delay_s * 1e9) as u64;
            publish_from = Some(start);
            next_fault = start + (fault_period_ns * (0.5 + rng.random::<f64>())) as u64;
        }
        if let Some(start) = publish_from.filter(|&s| now >= s) {
            let t = (now - start) as f64 / 1e9;
            // What to send this period, and whether it ends a pause.
            let mut ends_pause = false;
            let send: Option<Option<Fault>> = match mode {
                Mode::Gap { until, then } if now >= until => {
                    mode = match then {
                        Some(_) => Mode::Gap {
                            until: now + gap_ns,
                            then: None,
                        },
                        None => Mode::Normal,
                    };
                    Some(then)
                }
                Mode::Pause { until, since, restart } if now >= until => {
                    let kind = if restart { Fault::Restart } else { Fault::Pause };
                    if restart {
                        seq = 0;
                    }
                    counts.faults[kind as usize] += 1;
                    win_counts.faults[kind as usize] += 1;
                    events.push(Event {
                        kind,
                        start_ns: since,
                        end_ns: now,
                        silent_ns: now - since,
                    });
                    mode = Mode::Normal;
                    ends_pause = true;
                    Some(None)
                }
                Mode::Gap { .. } | Mode::Pause { .. } => None,
                Mode::Normal if now >= next_fault => {
                    let kind = Fault::ALL[fault_turn % Fault::ALL.len()];
                    fault_turn += 1;
                    next_fault = now + (fault_period_ns * (0.5 + rng.random::<f64>())) as u64;
                    match kind {
                        Fault::Pause | Fault::Restart => {
                            let ms = 80.0 + 120.0 * rng.random::<f64>();
                            mode = Mode::Pause {
                                until: now + (ms * 1e6) as u64,
                                since: last_sent,
                                restart: kind == Fault::Restart,
                            };
                        }
                        _ => {
                            mode = Mode::Gap {
                                until: now + gap_ns,
                                then: Some(kind),
                            }
                        }
                    }
                    None
                }
                Mode::Normal => Some(None),
            };
            if let Some(fault) = send {
                let shape = generate(t, args.mass, &mut state);
                state.version = helicoid_ipc::CONTACT_STATE_VERSION;
                if fault != Some(Fault::Repeat) {
                    seq += 1;
                }
                state.sequence = seq.max(1);
                let stamp = monotonic_now_ns();
                state.stamp_ns = stamp;
                match fault {
                    Some(kind) => {
                        corrupt(kind, &mut state, stamp);
                        counts.faults[kind as usize] += 1;
                        win_counts.faults[kind as usize] += 1;
                        events.push(Event {
                            kind,
                            start_ns: stamp,
                            end_ns: stamp + gap_ns,
                            silent_ns: 0,
                        });
                    }
                    None => {
                        for c in [&mut counts, &mut win_counts] {
                            c.valid += 1;
                            c.stance[shape.stance] += 1;
                            c.phases[PHASES.iter().position(|p| p.0 == shape.phase).unwrap_or(0)] += 1;
                            c.beyond_cones += shape.beyond_cones as u64;
                            c.mu_override += shape.mu_override as u64;
                        }
                    }
                }
                match publisher.publish(&state) {
                    Ok(_) => {
                        counts.published += 1;
                        win_counts.published += 1;
                        last_sent = stamp;
                        if fault.is_none() {
                            if let Some(prev) = last_valid.filter(|&p| !ends_pause && stamp - p > timeout_ns) {
                                stalls.push(Stall {
                                    start_ns: prev,
                                    end_ns: stamp,
                                });
                            }
                            last_valid = Some(stamp);
                        }
                    }
                    Err(_) => counts.publish_errors += 1,
                }
            }
        }

        // Next deadline; skip (and count) periods this process overslept.
        deadline += period;
        let after = monotonic_now_ns();
        if after > deadline {
            let missed = (after - deadline) / period + 1;
            counts.skipped_periods += missed;
            deadline += missed * period;
        }
    }
    // The node's last outputs (it is stopped first).
    mirror.drain();
    let elapsed = (monotonic_now_ns() - launch) as f64 / 1e9;
    let publishing_s = publish_from.map_or(0.0, |p| (monotonic_now_ns().saturating_sub(p)) as f64 / 1e9);
    // Faults whose effect ended before the node's last output: the ones it must have counted.
    let seen_by_node = |t: u64| mirror.first_stamp.is_some() && t <= mirror.last_stamp;
    let before_stop: Vec<Event> = events.iter().filter(|e| seen_by_node(e.end_ns)).copied().collect();
    let mut stalls_before_stop: Vec<Stall> = stalls.iter().filter(|s| seen_by_node(s.end_ns)).copied().collect();
    // A pause the node's stop cut short (its last output came inside it): the node counted
    // input_timeout ticks up to its last output, though the pause ended after it (or never:
    // this process stopped inside it). Its silence up to that output counts, as a stall's.
    let cut = events
        .iter()
        .filter(|e| matches!(e.kind, Fault::Pause | Fault::Restart))
        .map(|e| (e.start_ns, e.end_ns))
        .chain(match mode {
            Mode::Pause { since, .. } => Some((since, u64::MAX)),
            _ => None,
        })
        .find(|&(start, end)| seen_by_node(start) && !seen_by_node(end));
    if let Some((start, _)) = cut {
        stalls_before_stop.push(Stall {
            start_ns: start,
            end_ns: mirror.last_stamp,
        });
    }
    // Runs of rejected_input on the mirror that no invalid sample explains: the node rejected a
    // valid sample (or a fault's window is too narrow); and invalid samples with no run seen
    // (mirror losses, or the node never saw the sample as the newest).
    let invalid: Vec<&Event> = events.iter().filter(|e| e.kind.invalid()).collect();
    let explains = |e: &Event, t: u64| t + 20_000_000 >= e.start_ns && t <= e.end_ns + 5_000_000;
    let unexplained: Vec<u64> = mirror
        .rejected_starts
        .iter()
        .copied()
        .filter(|&t| !invalid.iter().any(|e| explains(e, t)))
        .collect();
    let unseen = invalid
        .iter()
        .filter(|e| e.end_ns <= mirror.last_stamp && !mirror.rejected_starts.iter().any(|&t| explains(e, t)))
        .count();
    let report = json!({
        "elapsed_s": elapsed,
        "publishing_s": publishing_s,
        "rate_hz": args.rate,
        "seed": args.seed,
        "mass_kg": args.mass,
        "published": counts.published,
        "valid": counts.valid,
        "publish_errors": counts.publish_errors,
        "faults": fault_summary(&events, &stalls, args.rate, INPUT_TIMEOUT_MS),
        "faults_before_node_stop": fault_summary(&before_stop, &stalls_before_stop, args.rate, INPUT_TIMEOUT_MS),
        "valid_by_stance": Value::Object((0..7).filter(|&k| counts.stance[k] > 0)
            .map(|k| (format!("{k}_feet"), json!(counts.stance[k]))).collect()),
        "valid_by_phase": Value::Object(PHASES.iter().enumerate()
            .map(|(i, p)| (p.0.to_string(), json!(counts.phases[i]))).collect()),
        "valid_beyond_cones": counts.beyond_cones,
        "valid_with_mu_override": counts.mu_override,
        "publisher_wake_late_us": late.summary_us(),
        "publisher_skipped_periods": counts.skipped_periods,
        "mirror": mirror.json(),
        "rejected_runs": {
            "seen": mirror.rejected_starts.len(),
            "unexplained": unexplained.len(),
            "unexplained_at_s": unexplained.iter().take(50)
                .map(|t| t.saturating_sub(mirror.first_stamp.unwrap_or(0)) as f64 / 1e9).collect::<Vec<_>>(),
            "invalid_without_run": unseen,
        },
    });
    let f = &report["faults"];
    eprintln!(
        "soak_publisher: {} samples in {:.1} s ({} valid, {} invalid, {} stale, {} pauses, {} restarts); mirror {} outputs",
        counts.published, elapsed, counts.valid, f["invalid"], f["stale"], f["pauses"], f["restarts"], mirror.received
    );
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&report).unwrap_or_default() + "\n";
        if let Err(e) = std::fs::write(path, text) {
            eprintln!("soak_publisher: --report {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
