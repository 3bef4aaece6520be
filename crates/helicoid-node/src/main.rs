//! The `helicoid` binary.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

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
        Command::Solve { scenario, json } => {
            let out = helicoid_node::solve::solve_file(&scenario)
                .map_err(|e| anyhow::anyhow!("{}: {}", scenario.display(), e))?;
            let text = if json { serde_json::to_string(&out)? + "\n" } else { helicoid_node::solve::table(&out) };
            write_stdout(&text)
        }
    }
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
