//! The `helicoid` binary.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use helicoid_node::config::{NodeConfig, Override, DEFAULT_CONFIG};
use helicoid_node::node::RunOptions;
use helicoid_node::result::{StatsSnapshot, Status};

/// helicoid: force allocation for walking robots (Kumar & Waldron's helicoidal
/// equilibrating field plus friction-cone interaction forces).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the real-time node: iceoryx2 contact state in, foot forces out on ROS 2
    /// (`/foot_forces`) and iceoryx2. Stops on SIGINT/SIGTERM after finishing the tick.
    Run {
        /// Node configuration (YAML), watched for live changes. Default: the embedded
        /// config/hexapod.yaml (no hot reload).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Overrides one configuration value: KEY is the dotted YAML path
        /// (`legs.defaults.mu`, `legs.list.1.mu`, `ipc.prefix`), VALUE is YAML. Repeatable;
        /// applied to the file (or the embedded config) before it is checked, and again to
        /// every reloaded content, so the override beats the file while the node runs.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
        /// Write per-tick timing (wake lateness, compute, input age; ns) as CSV at exit.
        /// Needs --duration.
        #[arg(long, requires = "duration")]
        trace: Option<PathBuf>,
        /// Write the final loop statistics as one JSON object to this file at exit (the
        /// `StatsSnapshot` fields, `status` with the tick count per status name,
        /// `stopped_by` "signal" or "duration", `run_s`). Written to FILE.tmp, then renamed.
        #[arg(long)]
        summary: Option<PathBuf>,
    },
    /// Validates a node configuration file and exits (0 when valid).
    CheckConfig {
        /// The file.
        file: PathBuf,
        /// Overrides one value, as `helicoid run --set`. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
    },
    /// Allocates the forces of one scenario file (YAML or JSON) and prints them.
    Solve {
        /// The scenario file.
        scenario: PathBuf,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            config,
            set,
            duration,
            trace,
            summary: summary_path,
        } => {
            let cfg = match &config {
                Some(path) => {
                    NodeConfig::load_with(path, &set).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?
                }
                None => NodeConfig::from_yaml_with(DEFAULT_CONFIG, &set)
                    .map_err(|e| anyhow::anyhow!("embedded config: {e}"))?,
            };
            let stop = Arc::new(AtomicBool::new(false));
            signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))?;
            signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))?;
            tracing::info!(
                "helicoid node: config {}, {} legs at {} Hz, input {:?}, output /foot_forces and {:?}",
                config
                    .as_deref()
                    .map_or("embedded config/hexapod.yaml".into(), |p| p.display().to_string()),
                cfg.legs.list.len(),
                cfg.control.rate_hz,
                cfg.ipc.contact_state_service,
                cfg.ipc.foot_forces_service
            );
            // Loaded here, quietly, so that iceoryx2's "No config file was loaded" warning
            // (about its own iceoryx2.toml) does not read as if the node's config were missing.
            let (iceoryx2, iceoryx2_source) = helicoid_ipc::iceoryx2_config();
            let prefix = match &cfg.ipc.prefix {
                Some(p) => format!("{p:?} (ipc.prefix)"),
                None => format!("{:?} (no ipc.prefix: iceoryx2's)", iceoryx2.global.prefix.to_string()),
            };
            tracing::info!("iceoryx2 config: {iceoryx2_source}; prefix {prefix}");
            let opts = RunOptions {
                config_path: config,
                overrides: set,
                duration_s: duration,
                trace_path: trace,
            };
            let started = std::time::Instant::now();
            let summary = helicoid_node::node::run(cfg, opts, Arc::clone(&stop))?;
            let s = summary.stats;
            if let Some(path) = &summary_path {
                let mut report = FinalReport::new(&s, stop.load(Ordering::Relaxed), started.elapsed().as_secs_f64());
                report.lifecycle = summary.lifecycle.as_ref().map(LifecycleSummary::new);
                write_summary(path, &report).map_err(|e| anyhow::anyhow!("--summary {}: {e}", path.display()))?;
            }
            tracing::info!(
                "stopped after {} ticks ({} woken by input, trigger {}): {} overruns, {} rejected and {} stale samples; wake-up p99 {:.1} µs, compute p99 {:.1} µs, p50 {:.1} µs; exact path answered {} of {} solved ticks",
                s.ticks,
                s.input_ticks,
                s.trigger.as_str(),
                s.overruns,
                s.rejected_samples,
                s.stale_samples,
                s.wakeup_us[1],
                s.compute_us[1],
                s.compute_us[0],
                s.exact_answers,
                s.status_counts[Status::Solved as usize]
            );
            Ok(())
        }
        Command::CheckConfig { file, set } => {
            let cfg = NodeConfig::load_with(&file, &set).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
            write_stdout(&format!(
                "{}: valid ({} legs, {} Hz)\n",
                file.display(),
                cfg.legs.list.len(),
                cfg.control.rate_hz
            ))
        }
        Command::Solve { scenario, json } => {
            let out = helicoid_node::solve::solve_file(&scenario)
                .map_err(|e| anyhow::anyhow!("{}: {}", scenario.display(), e))?;
            let text = if json {
                serde_json::to_string(&out)? + "\n"
            } else {
                helicoid_node::solve::table(&out)
            };
            write_stdout(&text)
        }
    }
}

/// What `helicoid run --summary FILE` writes at exit.
#[derive(serde::Serialize)]
struct FinalReport<'a> {
    /// The loop's final statistics, their fields at the top level.
    #[serde(flatten)]
    stats: &'a StatsSnapshot,
    /// Ticks per status name (the same numbers as `status_counts`, by name).
    status: BTreeMap<&'static str, u64>,
    /// "signal" (SIGINT/SIGTERM) or "duration" (`--duration` elapsed).
    stopped_by: &'static str,
    /// Wall time of the run including setup and shutdown, s (an upper bound of the
    /// loop's own time).
    run_s: f64,
    /// A managed node's lifecycle (`ros.lifecycle: true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    lifecycle: Option<LifecycleSummary>,
}

/// The `lifecycle` object of the summary.
#[derive(serde::Serialize)]
struct LifecycleSummary {
    /// The final state's label.
    state: &'static str,
    /// Transitions taken, in all.
    transitions_total: u64,
    /// Each transition taken, `label (start -> goal)`: how often.
    transitions: BTreeMap<String, u64>,
    /// `change_state` requests refused.
    refused: u64,
}

impl LifecycleSummary {
    fn new(r: &helicoid_node::lifecycle::Report) -> Self {
        LifecycleSummary {
            state: r.state.label(),
            transitions_total: r.total(),
            transitions: r.counts().into_iter().collect(),
            refused: r.refused,
        }
    }
}

impl<'a> FinalReport<'a> {
    fn new(stats: &'a StatsSnapshot, signalled: bool, run_s: f64) -> Self {
        FinalReport {
            stats,
            status: Status::ALL
                .iter()
                .map(|st| (st.as_str(), stats.status_counts[*st as usize]))
                .collect(),
            stopped_by: if signalled { "signal" } else { "duration" },
            run_s,
            lifecycle: None,
        }
    }
}

/// Writes `report` as JSON to `path.tmp` and renames it to `path`, so that a reader
/// never sees a partial file.
fn write_summary(path: &Path, report: &FinalReport<'_>) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let text = serde_json::to_string_pretty(report).map_err(std::io::Error::other)? + "\n";
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

/// Writes to stdout; a closed pipe (`helicoid solve ... | head`) is not an error.
fn write_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // `ros2_client::distributions=error`: ros2-client warns "ROS_DISTRO is not set" on
    // every start; the node needs no ROS installation, so that is the normal case (a
    // ROS_DISTRO naming another distribution than jazzy or rolling is still an error).
    // Colour only on a terminal: a log redirected to a file gets no escape codes.
    // NO_COLOR (any value) turns it off on a terminal too.
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(
                    "info,rustdds=error,ros2_client=warn,ros2_client::distributions=error",
                )
            }),
        )
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .init();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: serde errors may span lines.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("helicoid: {msg}");
            ExitCode::from(2)
        }
    }
}
