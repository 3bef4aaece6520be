//! Which iceoryx2 configuration this process uses, loaded without iceoryx2's own warning.
//!
//! iceoryx2 reads its process-wide configuration on first use from the first `iceoryx2.toml`
//! that loads, in this order: `config/iceoryx2.toml` under the working directory,
//! `~/.config/iceoryx2/iceoryx2.toml`, `/etc/iceoryx2/iceoryx2.toml`. Without one it warns
//! "No config file was loaded, a config with default values will be used" on stderr, which
//! reads as if helicoid's own configuration were missing. [`iceoryx2_config`] does the same
//! lookup with iceoryx2's log quiet and says which file, if any, it took, so that a program
//! can log that plainly.
//!
//! ```
//! let (config, source) = helicoid_ipc::iceoryx2_config();
//! assert!(!config.global.prefix.is_empty());
//! println!("iceoryx2 config: {source}");
//! ```

use std::fmt;
use std::sync::OnceLock;

use iceoryx2::config::Config;
use iceoryx2::prelude::{set_log_level, set_log_level_from_env_or, FilePath, LogLevel, SemanticString};

/// Where the process's iceoryx2 configuration came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Iceoryx2ConfigSource {
    /// This `iceoryx2.toml`, the first of iceoryx2's search paths that loaded.
    File(String),
    /// No `iceoryx2.toml` loaded: iceoryx2's built-in defaults.
    Defaults,
}

impl fmt::Display for Iceoryx2ConfigSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Iceoryx2ConfigSource::File(path) => write!(f, "{path}"),
            Iceoryx2ConfigSource::Defaults => f.write_str(
                "iceoryx2's built-in defaults (no iceoryx2.toml in ./config, ~/.config/iceoryx2 or /etc/iceoryx2)",
            ),
        }
    }
}

/// iceoryx2's search paths for `iceoryx2.toml`, in its order (the user's directory from
/// `$HOME`; iceoryx2 takes it from the password database, which agrees unless `HOME` was
/// changed).
fn candidates() -> Vec<FilePath> {
    let mut paths = vec![Config::default_config_file_path()];
    if let Some(home) = std::env::var_os("HOME") {
        let user = format!("{}/.config/iceoryx2/iceoryx2.toml", home.to_string_lossy());
        if let Ok(p) = FilePath::new(user.as_bytes()) {
            paths.push(p);
        }
    }
    if let Ok(p) = FilePath::new(b"/etc/iceoryx2/iceoryx2.toml") {
        paths.push(p);
    }
    paths
}

/// The process-wide iceoryx2 configuration (`Config::global_config()`) and where it came
/// from. The first call loads it as iceoryx2 would, with iceoryx2's log level raised to
/// errors meanwhile (so its "No config file was loaded" warning is not printed), then
/// sets iceoryx2's log level from `IOX2_LOG_LEVEL` (trace, debug, info, warn, error,
/// fatal), default info: iceoryx2's own default. Later calls return the same answer.
pub fn iceoryx2_config() -> (&'static Config, &'static Iceoryx2ConfigSource) {
    static SOURCE: OnceLock<Iceoryx2ConfigSource> = OnceLock::new();
    let source = SOURCE.get_or_init(|| {
        set_log_level(LogLevel::Error);
        // The same rule as iceoryx2's: the first file that loads.
        let found = candidates().into_iter().find(|p| Config::from_file(p).is_ok());
        let source = match &found {
            Some(path) => match Config::setup_global_config_from_file(path) {
                Ok(_) => Iceoryx2ConfigSource::File(path.to_string()),
                Err(_) => Iceoryx2ConfigSource::Defaults,
            },
            None => Iceoryx2ConfigSource::Defaults,
        };
        // Loads the defaults when no file did (quietly), else returns the file's.
        let _ = Config::global_config();
        set_log_level_from_env_or(LogLevel::Info);
        source
    });
    (Config::global_config(), source)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_source_names_a_file_that_loads_or_the_defaults() {
        let (config, source) = iceoryx2_config();
        match source {
            Iceoryx2ConfigSource::File(path) => {
                let loaded = Config::from_file(&FilePath::new(path.as_bytes()).unwrap()).unwrap();
                assert_eq!(&loaded, config);
            }
            Iceoryx2ConfigSource::Defaults => {
                assert!(candidates().iter().all(|p| Config::from_file(p).is_err()));
                assert_eq!(config, &Config::default());
            }
        }
    }
}
