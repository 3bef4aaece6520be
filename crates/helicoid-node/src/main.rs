//! The `helicoid` binary.

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use helicoid_node::config::{ConfigError, NodeConfig, Override, DEFAULT_CONFIG};
use helicoid_node::node::RunOptions;
use helicoid_node::result::{StatsSnapshot, Status};
use helicoid_node::ros_args::{configure, split, RosArgs};

/// helicoid: force allocation for walking robots (Kumar & Waldron's helicoidal
/// equilibrating field plus friction-cone interaction forces).
#[derive(Parser)]
#[command(
    version,
    about,
    after_help = "Without a command, `helicoid` runs the node (as `ros2 run helicoid helicoid` does).\n\n\
        ROS 2 arguments, anywhere after the program name, as every ROS 2 node takes them:\n  \
        --ros-args [-r FROM:=TO | -r __node:=NAME | -r __ns:=/NS] [-p NAME:=VALUE] \
        [--params-file FILE] [--log-level [LOGGER:=]LEVEL] [--disable-rosout-logs] \
        [--disable-stdout-logs] [--disable-external-lib-logs] [--]\n\
        Precedence: --config file < --set < --params-file < -p < later parameter sets."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// The options of `helicoid run`.
#[derive(Args, Default)]
struct RunArgs {
    /// Node configuration (YAML), watched for live changes. Default: the embedded
    /// config/hexapod.yaml (no hot reload).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Overrides one configuration value: KEY is the dotted YAML path
    /// (`legs.defaults.mu`, `legs.lm.mu` for the leg `lm`, `ipc.prefix`), VALUE is YAML. Repeatable;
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
}

#[derive(Subcommand)]
enum Command {
    /// Runs the real-time node: iceoryx2 contact state in, foot forces out on ROS 2
    /// (`foot_forces` in the node's namespace) and iceoryx2. Stops on SIGINT/SIGTERM after
    /// finishing the tick.
    Run(RunArgs),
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

/// The configuration of `path` (or the embedded one) with `set` and `ros` applied, and the
/// warnings of the ROS arguments; errors name the file.
fn load(path: Option<&Path>, set: &[Override], ros: &RosArgs) -> Result<(NodeConfig, Vec<String>)> {
    match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
                path: p.display().to_string(),
                source,
            })?;
            configure(&text, set, ros).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))
        }
        None => configure(DEFAULT_CONFIG, set, ros).map_err(|e| anyhow::anyhow!("embedded config: {e}")),
    }
}

fn run(cli: Cli, ros: RosArgs) -> Result<()> {
    match cli.command.unwrap_or_else(|| Command::Run(RunArgs::default())) {
        Command::Run(RunArgs {
            config,
            set,
            duration,
            trace,
            summary: summary_path,
        }) => {
            let (cfg, warnings) = load(config.as_deref(), &set, &ros)?;
            init_logging(&ros, &cfg.ros.fully_qualified_name());
            log_warnings(&ros, &warnings);
            let stop = Arc::new(AtomicBool::new(false));
            signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))?;
            signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))?;
            tracing::info!(
                "helicoid node {}: config {}, {} legs at {} Hz, input {:?}, output {} and {:?}",
                cfg.ros.fully_qualified_name(),
                config
                    .as_deref()
                    .map_or("embedded config/hexapod.yaml".into(), |p| p.display().to_string()),
                cfg.legs.list.len(),
                cfg.control.rate_hz,
                cfg.ipc.contact_state_service,
                cfg.ros
                    .resolve_topic(&cfg.ros.foot_forces_topic)
                    .unwrap_or_else(|_| cfg.ros.foot_forces_topic.clone()),
                cfg.ipc.foot_forces_service
            );
            if !ros.is_empty() {
                tracing::info!(
                    "ROS arguments: node {}, remappings {:?}, params files {:?}",
                    cfg.ros.fully_qualified_name(),
                    cfg.ros.remappings,
                    ros.param_files
                );
            }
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
                ros_args: ros,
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
            init_logging(&ros, "helicoid");
            let (cfg, warnings) = load(Some(&file), &set, &ros)?;
            log_warnings(&ros, &warnings);
            write_stdout(&format!(
                "{}: valid ({} legs, {} Hz)\n",
                file.display(),
                cfg.legs.list.len(),
                cfg.control.rate_hz
            ))
        }
        Command::Solve { scenario, json } => {
            init_logging(&ros, "helicoid");
            let out = helicoid_solve::solve::solve_file(&scenario)
                .map_err(|e| anyhow::anyhow!("{}: {}", scenario.display(), e))?;
            let text = if json {
                serde_json::to_string(&out)? + "\n"
            } else {
                helicoid_solve::solve::table(&out)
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

/// The default log filter. `ros2_client::distributions=error`: ros2-client warns
/// "ROS_DISTRO is not set" on every start; the node needs no ROS installation, so that is
/// the normal case (a ROS_DISTRO naming another distribution than jazzy or rolling is still
/// an error).
const DEFAULT_LOG_FILTER: &str = "info,rustdds=error,ros2_client=warn,ros2_client::distributions=error";

/// Starts logging to stderr: `--log-level` (and `--disable-external-lib-logs`) when given,
/// else `RUST_LOG`, else [`DEFAULT_LOG_FILTER`]; nothing with `--disable-stdout-logs`.
/// `node_logger` is the node's fully qualified name, whose rcl logger name
/// (`hex1.legs`) `--log-level NAME:=LEVEL` may use.
fn init_logging(ros: &RosArgs, node_fq_name: &str) {
    let node_logger = node_fq_name.trim_start_matches('/').replace('/', ".");
    let filter = match ros.log_filter("info", &node_logger) {
        Some(f) => tracing_subscriber::EnvFilter::new(f),
        None => tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_LOG_FILTER)),
    };
    // Colour only on a terminal: a log redirected to a file gets no escape codes.
    // NO_COLOR (any value) turns it off on a terminal too.
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none();
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_ansi(ansi);
    if ros.stdout_logs == Some(false) {
        builder.with_writer(std::io::sink).init();
    } else {
        builder.with_writer(std::io::stderr).init();
    }
}

/// Logs what the ROS arguments warned of (deprecated forms, settings without effect,
/// parameters of a shared params file this node does not have).
fn log_warnings(ros: &RosArgs, more: &[String]) {
    for w in ros.warnings.iter().chain(more) {
        tracing::warn!("{w}");
    }
}

/// The command line as UTF-8 strings; an argument that is not UTF-8 is refused.
fn utf8_args() -> Result<Vec<String>, String> {
    std::env::args_os()
        .enumerate()
        .map(|(i, a)| {
            a.into_string()
                .map_err(|a| format!("argument {i} ({a:?}) is not valid UTF-8"))
        })
        .collect()
}

fn main() -> ExitCode {
    // The ROS arguments first (`--ros-args ... [--]`), as rcl takes them out of argv; the
    // rest is helicoid's own command line.
    let (own, ros) = match utf8_args().and_then(|a| split(a).map_err(|e| e.to_string())) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("helicoid: {e}");
            return ExitCode::from(2);
        }
    };
    let cli = Cli::parse_from(own);
    match run(cli, ros) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: serde errors may span lines.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("helicoid: {msg}");
            ExitCode::from(2)
        }
    }
}
