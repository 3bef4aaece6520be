//! ROS 2 command-line arguments, parsed as rcl parses them (`rcl/src/rcl/arguments.c`,
//! `remap.c`, `rcl_yaml_param_parser`) and applied to the node configuration.
//!
//! Everything between `--ros-args` and `--` (or the end) is a ROS argument: `-r`/`--remap`
//! rules (`__node:=`, `__ns:=`, `from:=to`, `rostopic://` / `rosservice://`, an optional
//! `node:` prefix), `-p`/`--param name:=value` (the value typed as rcl types YAML),
//! `--params-file FILE` (the ROS parameters format: node-name keys with `*` and `**`
//! wildcards, nested namespaces, `ros__parameters`, nested or dotted names), `--log-level`
//! (`LEVEL` or `LOGGER:=LEVEL`), `--enable-`/`--disable-` `stdout-logs`, `rosout-logs`,
//! `external-lib-logs`, `--log-file-name`, `--log-config-file` and `-e`/`--enclave`. An
//! argument that is none of these is refused, as rclcpp refuses it (`found unknown ROS
//! arguments: '...'`); so is an enclave (helicoid has no DDS security) and a wildcard or
//! back-reference in a remap rule (rcl: not implemented). Outside `--ros-args`, a lone
//! `from:=to` is a remap rule in its deprecated form (with rcl's warning).
//!
//! Precedence, lowest first: the `--config` file, `--set`, then the ROS arguments: params
//! files in order (their entries in file order), then every `-p` in order; live parameter
//! sets and hot reloads come after (a reload applies `--set` and the ROS arguments again).
//! Pure functions: no ROS, no I/O but reading the params files.
//!
//! ```
//! use helicoid_node::{config::{NodeConfig, DEFAULT_CONFIG}, ros_args::split};
//! let argv = ["helicoid", "run", "--ros-args", "-r", "__ns:=/hex1", "-r", "__node:=legs",
//!             "-p", "legs.defaults.mu:=0.3", "-r", "foot_forces:=forces"];
//! let (own, ros) = split(argv.iter().map(|s| s.to_string())).unwrap();
//! assert_eq!(own, ["helicoid", "run"]);
//! let cfg = ros.apply(NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()).unwrap();
//! assert_eq!((cfg.ros.namespace.as_str(), cfg.ros.node_name.as_str()), ("/hex1", "legs"));
//! assert_eq!(cfg.legs.defaults.mu, 0.3);
//! assert_eq!(cfg.ros.resolve_topic(&cfg.ros.foot_forces_topic).unwrap(), "/hex1/forces");
//! let bad = split(["helicoid", "--ros-args", "--bogus"].iter().map(|s| s.to_string()));
//! assert_eq!(bad.unwrap_err().to_string(), "found unknown ROS arguments: '--bogus'");
//! ```

use std::path::{Path, PathBuf};

use ros2_client::parameters::{Parameter, ParameterValue};
use yaml_rust2::parser::{Event, Parser};
use yaml_rust2::scanner::TScalarStyle;

use crate::config::{ConfigError, NodeConfig, Override};
use crate::params::{self, ParamError};
use crate::ros_names::{node_prefix, Remap, RemapError, RemapRule};

/// Why the ROS arguments are refused. Display names the argument, as rcl's messages do.
#[derive(Debug, thiserror::Error)]
pub enum RosArgsError {
    /// A flag with nothing after it (`-r` as the last argument).
    #[error("couldn't parse trailing {flag} flag: {what}")]
    Trailing {
        /// The flag.
        flag: String,
        /// What it wanted, e.g. "no remap rule found".
        what: &'static str,
    },
    /// A remap rule rcl would not parse.
    #[error(transparent)]
    Remap(#[from] RemapError),
    /// A `-p` rule rcl would not parse.
    #[error("couldn't parse parameter override rule '{rule}': {reason}")]
    Param {
        /// The rule as given.
        rule: String,
        /// Why.
        reason: String,
    },
    /// A `--log-level` rule rcl would not parse.
    #[error("couldn't parse log level '{rule}': {reason}")]
    LogLevel {
        /// The rule as given.
        rule: String,
        /// Why.
        reason: &'static str,
    },
    /// A params file that cannot be read.
    #[error("couldn't read params file {path}: {source}")]
    ParamsFileRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A params file that is not in the ROS parameters format.
    #[error("couldn't parse params file {path}: {reason}")]
    ParamsFile {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A security enclave: helicoid's DDS participant has no security plugins, and running
    /// without the security the launch asked for would be worse than not running.
    #[error("-e/--enclave {0}: helicoid does not support SROS2 security enclaves (its DDS participant has no security plugins)")]
    Enclave(String),
    /// Arguments after `--ros-args` that are no ROS argument (rclcpp's UnknownROSArgsError).
    #[error("found unknown ROS arguments: '{}'", .0.join("', '"))]
    Unknown(Vec<String>),
    /// A parameter given by `-p` or a params file is refused by the configuration.
    #[error("{origin}: {source}")]
    Parameter {
        /// Where it came from: `-p NAME:=VALUE` or `--params-file FILE`.
        origin: String,
        /// Why.
        #[source]
        source: ParamError,
    },
}

/// A logging severity, as `rcutils_logging_severity_level_from_string` reads it
/// (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// `unset`: the logger follows its parent (here: the default).
    Unset,
    /// `debug`.
    Debug,
    /// `info`.
    Info,
    /// `warn`.
    Warn,
    /// `error`.
    Error,
    /// `fatal` (tracing has no fatal: error).
    Fatal,
}

impl Severity {
    fn parse(s: &str) -> Option<Severity> {
        Some(match s.to_ascii_uppercase().as_str() {
            "UNSET" => Severity::Unset,
            "DEBUG" => Severity::Debug,
            "INFO" => Severity::Info,
            "WARN" => Severity::Warn,
            "ERROR" => Severity::Error,
            "FATAL" => Severity::Fatal,
            _ => return None,
        })
    }

    /// The tracing level's name; `None` for unset.
    pub fn tracing(self) -> Option<&'static str> {
        match self {
            Severity::Unset => None,
            Severity::Debug => Some("debug"),
            Severity::Info => Some("info"),
            Severity::Warn => Some("warn"),
            Severity::Error | Severity::Fatal => Some("error"),
        }
    }
}

/// One parameter value with its node-name pattern and where it came from.
#[derive(Clone, Debug, PartialEq)]
struct ParamEntry {
    /// Node-name pattern, absolute (`/**`, `/hex1/legs`, `/*/legs`).
    node: String,
    name: String,
    value: ParameterValue,
    /// `-p RULE` or `--params-file FILE`.
    origin: String,
    /// From `-p` (applied after every params file).
    cli: bool,
    /// From a wildcard key of a params file: a name this node does not have is skipped (a
    /// shared file names other nodes' parameters), with a warning.
    shared: bool,
}

/// The ROS arguments of one command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r` rules, in order (the deprecated bare form included).
    pub remaps: Vec<RemapRule>,
    params: Vec<ParamEntry>,
    /// The params files, in order.
    pub param_files: Vec<PathBuf>,
    /// `--log-level LEVEL`: the default level (the last one given).
    pub log_level: Option<Severity>,
    /// `--log-level LOGGER:=LEVEL`, in order.
    pub logger_levels: Vec<(String, Severity)>,
    /// `--enable-`/`--disable-stdout-logs`: `Some(false)` when disabled.
    pub stdout_logs: Option<bool>,
    /// `--enable-`/`--disable-rosout-logs`.
    pub rosout_logs: Option<bool>,
    /// `--enable-`/`--disable-external-lib-logs`.
    pub external_lib_logs: Option<bool>,
    /// `--log-file-name PREFIX` (helicoid writes no log file: reported, not used).
    pub log_file_name: Option<String>,
    /// `--log-config-file FILE` (no external logging library: reported, not used).
    pub log_config_file: Option<PathBuf>,
    /// Warnings to log once logging is up (deprecated forms, unused settings).
    pub warnings: Vec<String>,
}

/// Separates the ROS arguments of `argv` from the program's own, as `rcl_parse_arguments`
/// does, and parses them. Returns the program's own arguments (the program name first).
pub fn split(argv: impl IntoIterator<Item = String>) -> Result<(Vec<String>, RosArgs), RosArgsError> {
    let argv: Vec<String> = argv.into_iter().collect();
    let mut own = Vec::with_capacity(argv.len());
    let mut ros = RosArgs::default();
    let mut unknown = Vec::new();
    let mut in_ros = false;
    let mut i = 0;
    while i < argv.len() {
        let a = argv[i].as_str();
        let next = argv.get(i + 1).map(String::as_str);
        i += 1;
        if !in_ros {
            if a == "--ros-args" {
                in_ros = true;
            } else if let Some(rule) = (i > 1 && a.contains(":=") && !a.starts_with('-'))
                .then(|| RemapRule::parse(a).ok())
                .flatten()
            {
                // rcl: "Found remap rule '...'. This syntax is deprecated."
                ros.warnings.push(format!(
                    "found remap rule '{a}'. This syntax is deprecated. Use '--ros-args --remap {a}' instead."
                ));
                ros.remaps.push(rule);
            } else {
                own.push(a.to_string());
            }
            continue;
        }
        let value = |what: &'static str| {
            next.ok_or_else(|| RosArgsError::Trailing {
                flag: a.to_string(),
                what,
            })
        };
        match a {
            "--ros-args" => {}
            "--" => in_ros = false,
            "-p" | "--param" => {
                ros.parse_param(value("no parameter override rule found")?)?;
                i += 1;
            }
            "-r" | "--remap" => {
                ros.remaps.push(RemapRule::parse(value("no remap rule found")?)?);
                i += 1;
            }
            "--params-file" => {
                let path = PathBuf::from(value("no file path provided")?);
                ros.params.extend(parse_params_file(&path)?);
                ros.param_files.push(path);
                i += 1;
            }
            "--log-level" => {
                ros.parse_log_level(value("no log level provided")?)?;
                i += 1;
            }
            "--log-file-name" => {
                ros.log_file_name = Some(value("no string prefix provided")?.to_string());
                i += 1;
            }
            "--log-config-file" => {
                ros.log_config_file = Some(PathBuf::from(value("no file path provided")?));
                i += 1;
            }
            "-e" | "--enclave" => return Err(RosArgsError::Enclave(value("no enclave path provided")?.into())),
            _ => {
                let flag = |suffix: &str| {
                    a.strip_suffix(suffix).and_then(|p| match p {
                        "--enable-" => Some(true),
                        "--disable-" => Some(false),
                        _ => None,
                    })
                };
                if let Some(on) = flag("stdout-logs") {
                    ros.stdout_logs = Some(on);
                } else if let Some(on) = flag("rosout-logs") {
                    ros.rosout_logs = Some(on);
                } else if let Some(on) = flag("external-lib-logs") {
                    ros.external_lib_logs = Some(on);
                } else {
                    unknown.push(a.to_string());
                }
            }
        }
    }
    if !unknown.is_empty() {
        return Err(RosArgsError::Unknown(unknown));
    }
    if let Some(p) = &ros.log_file_name {
        ros.warnings.push(format!(
            "--log-file-name {p}: helicoid writes no log file (its log goes to stderr and /rosout); ignored"
        ));
    }
    if let Some(p) = &ros.log_config_file {
        ros.warnings.push(format!(
            "--log-config-file {}: helicoid has no external logging library to configure; ignored",
            p.display()
        ));
    }
    Ok((own, ros))
}

impl RosArgs {
    /// Whether any ROS argument was given.
    pub fn is_empty(&self) -> bool {
        *self == RosArgs::default()
    }

    fn parse_param(&mut self, rule: &str) -> Result<(), RosArgsError> {
        let err = |reason: String| RosArgsError::Param {
            rule: rule.into(),
            reason,
        };
        let (node, rest) = node_prefix(rule);
        let (name, text) = rest.split_once(":=").ok_or_else(|| err("no ':=' separator".into()))?;
        if name.is_empty()
            || name
                .split('.')
                .any(|t| t.is_empty() || !t.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/'))
        {
            if name.contains('*') {
                return Err(err(
                    "wildcards in parameter names are not implemented (rcl refuses them too)".into(),
                ));
            }
            return Err(err(format!(
                "{name:?} is not a parameter name (tokens separated by '.')"
            )));
        }
        let value = parse_yaml(text)
            .and_then(|y| y.parameter())
            .map_err(|reason| err(format!("value {text:?}: {reason}")))?;
        self.params.push(ParamEntry {
            node: node.map_or_else(|| "/**".to_string(), |n| format!("/{n}")),
            name: name.into(),
            value,
            origin: format!("-p {rule}"),
            cli: true,
            shared: false,
        });
        Ok(())
    }

    fn parse_log_level(&mut self, rule: &str) -> Result<(), RosArgsError> {
        let err = |reason| RosArgsError::LogLevel {
            rule: rule.into(),
            reason,
        };
        match rule.split_once(":=") {
            Some((logger, level)) => {
                if logger.is_empty() {
                    return Err(err("the logger name is empty"));
                }
                let s = Severity::parse(level).ok_or(err(
                    "not a valid severity level (debug, info, warn, error, fatal, unset)",
                ))?;
                self.logger_levels.push((logger.into(), s));
            }
            None => {
                self.log_level = Some(Severity::parse(rule).ok_or(err(
                    "not a valid severity level (debug, info, warn, error, fatal, unset)",
                ))?)
            }
        }
        Ok(())
    }

    /// The parameters for the node `fq_name` in precedence order (params files, then `-p`),
    /// with the origin of each and whether it came from a wildcard key of a params file.
    fn parameters_for<'a>(&'a self, fq_name: &'a str) -> impl Iterator<Item = &'a ParamEntry> {
        let files = self.params.iter().filter(|p| !p.cli);
        let cli = self.params.iter().filter(|p| p.cli);
        files.chain(cli).filter(move |p| node_pattern_matches(&p.node, fq_name))
    }

    /// Applies the node name, namespace and name remaps (prepended to `ros.remappings`:
    /// the command line comes first) and the parameters to `cfg`, as rcl would for a node
    /// created from `cfg`'s name and namespace. The parameters go through the same checks
    /// as a parameter set, restart-only fields included (the node has not started); the
    /// result is validated. Parameters under a wildcard key of a params file that this
    /// node does not have are skipped and returned as warnings.
    pub fn apply(&self, cfg: NodeConfig) -> Result<NodeConfig, RosArgsError> {
        self.apply_with_warnings(cfg).map(|(c, _)| c)
    }

    /// [`apply`](Self::apply), also returning the warnings (skipped shared parameters).
    pub fn apply_with_warnings(&self, mut cfg: NodeConfig) -> Result<(NodeConfig, Vec<String>), RosArgsError> {
        let mut warnings = Vec::new();
        if self.is_empty() {
            return Ok((cfg, warnings));
        }
        let original = cfg.ros.node_name.clone();
        if let Some(Remap::NodeName(n)) = self
            .remaps
            .iter()
            .filter(|r| r.applies_to(&original))
            .map(|r| &r.remap)
            .find(|r| matches!(r, Remap::NodeName(_)))
        {
            cfg.ros.node_name = n.clone();
        }
        let name = cfg.ros.node_name.clone();
        if let Some(Remap::Namespace(ns)) = self
            .remaps
            .iter()
            .filter(|r| r.applies_to(&name))
            .map(|r| &r.remap)
            .find(|r| matches!(r, Remap::Namespace(_)))
        {
            cfg.ros.namespace = ns.clone();
        }
        let names: Vec<String> = self
            .remaps
            .iter()
            .filter(|r| matches!(r.remap, Remap::Name { .. }))
            .map(ToString::to_string)
            .collect();
        if !names.is_empty() {
            cfg.ros.remappings.splice(0..0, names);
        }
        cfg.validate().map_err(|source| RosArgsError::Parameter {
            origin: self
                .remaps
                .iter()
                .map(|r| format!("-r {r}"))
                .collect::<Vec<_>>()
                .join(" "),
            source: ParamError::Invalid {
                sets: "the remap rules".into(),
                source,
            },
        })?;
        let fq = cfg.ros.fully_qualified_name();
        for p in self.parameters_for(&fq) {
            let set = [Parameter {
                name: p.name.clone(),
                value: p.value.clone(),
            }];
            match params::apply_start(&cfg, &set) {
                Ok(new) => cfg = new,
                Err(ParamError::Unknown(n)) if p.shared => warnings.push(format!(
                    "{}: {n} under {} is not a parameter of {fq}: skipped",
                    p.origin, p.node
                )),
                Err(source) => {
                    return Err(RosArgsError::Parameter {
                        origin: p.origin.clone(),
                        source,
                    })
                }
            }
        }
        Ok((cfg, warnings))
    }

    /// The tracing filter the log-level arguments ask for, on top of `base` (the default
    /// directives): `--log-level LEVEL` sets the default level, `LOGGER:=LEVEL` a logger's
    /// (the node's logger, `node_logger`, is the default; other names are tracing targets,
    /// `rustdds`, `ros2_client`, `iceoryx2`, `helicoid_node::...`).
    /// `--disable-external-lib-logs` silences the DDS and iceoryx2 libraries. `None`: no
    /// log argument was given.
    pub fn log_filter(&self, base_level: &str, node_logger: &str) -> Option<String> {
        if self.log_level.is_none() && self.logger_levels.is_empty() && self.external_lib_logs.is_none() {
            return None;
        }
        let mut default = self
            .log_level
            .and_then(Severity::tracing)
            .unwrap_or(base_level)
            .to_string();
        let mut targets = Vec::new();
        for (logger, s) in &self.logger_levels {
            match (logger == node_logger, s.tracing()) {
                (true, Some(l)) => default = l.to_string(),
                (true, None) => {}
                (false, Some(l)) => targets.push(format!("{logger}={l}")),
                (false, None) => {}
            }
        }
        let libs = if self.external_lib_logs == Some(false) {
            "rustdds=off,ros2_client=off,iceoryx2=off"
        } else {
            "rustdds=error,ros2_client=warn,ros2_client::distributions=error"
        };
        let mut f = format!("{default},{libs}");
        for t in targets {
            f.push(',');
            f.push_str(&t);
        }
        Some(f)
    }
}

/// Why a configuration could not be made from a file's text, its `--set` overrides and the
/// ROS arguments.
#[derive(Debug, thiserror::Error)]
pub enum ConfigureError {
    /// The file or a `--set` override.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A ROS argument.
    #[error(transparent)]
    RosArgs(#[from] RosArgsError),
}

/// The configuration of `text` (YAML) with `overrides` (`--set`) and then `ros` applied, in
/// that order ([`NodeConfig::from_yaml_with`], [`RosArgs::apply`]), and the warnings of
/// the ROS arguments. The one way the binary and the hot reload make a configuration.
pub fn configure(
    text: &str,
    overrides: &[Override],
    ros: &RosArgs,
) -> Result<(NodeConfig, Vec<String>), ConfigureError> {
    let cfg = NodeConfig::from_yaml_with(text, overrides)?;
    Ok(ros.apply_with_warnings(cfg)?)
}

/// Whether a params-file node key (absolute; `*` one token, `**` any number) matches the
/// node's fully qualified name, as rclcpp's `parameter_map_from` matches (`/*` → `(/\w+)`,
/// `/**` → `(/\w+)*`).
pub fn node_pattern_matches(pattern: &str, fq_name: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((&"**", rest)) => (0..=n.len()).any(|k| go(rest, &n[k..])),
            Some((&"*", rest)) => !n.is_empty() && go(rest, &n[1..]),
            Some((tok, rest)) => n.first() == Some(tok) && go(rest, &n[1..]),
        }
    }
    let split = |s: &str| -> Vec<String> { s.split('/').filter(|t| !t.is_empty()).map(str::to_owned).collect() };
    let (p, n) = (split(pattern), split(fq_name));
    go(
        &p.iter().map(String::as_str).collect::<Vec<_>>(),
        &n.iter().map(String::as_str).collect::<Vec<_>>(),
    )
}

/// A YAML node as rcl's parser sees it: scalars keep whether they were quoted or tagged
/// `!!str` (rcl types unquoted scalars only).
#[derive(Clone, Debug, PartialEq)]
enum Yaml {
    Scalar { text: String, typed: bool },
    Seq(Vec<Yaml>),
    Map(Vec<(String, Yaml)>),
}

fn parse_yaml(text: &str) -> Result<Yaml, String> {
    let mut p = Parser::new_from_str(text);
    let mut next = || p.next_token().map(|(e, _)| e).map_err(|e| e.to_string());
    fn node(ev: Event, next: &mut dyn FnMut() -> Result<Event, String>) -> Result<Yaml, String> {
        match ev {
            Event::Scalar(text, style, _, tag) => {
                let str_tag = tag.is_some_and(|t| t.suffix == "str" || t.suffix.ends_with(":str"));
                let quoted = matches!(style, TScalarStyle::SingleQuoted | TScalarStyle::DoubleQuoted);
                Ok(Yaml::Scalar {
                    text,
                    typed: !(quoted || str_tag),
                })
            }
            Event::SequenceStart(..) => {
                let mut items = Vec::new();
                loop {
                    match next()? {
                        Event::SequenceEnd => return Ok(Yaml::Seq(items)),
                        e => items.push(node(e, next)?),
                    }
                }
            }
            Event::MappingStart(..) => {
                let mut entries = Vec::new();
                loop {
                    match next()? {
                        Event::MappingEnd => return Ok(Yaml::Map(entries)),
                        Event::Scalar(k, ..) => {
                            let v = next()?;
                            entries.push((k, node(v, next)?));
                        }
                        _ => return Err("a mapping key must be a plain name".into()),
                    }
                }
            }
            Event::Alias(_) => Err("anchors and aliases are not supported".into()),
            other => Err(format!("unexpected {other:?}")),
        }
    }
    loop {
        match next()? {
            Event::StreamStart | Event::DocumentStart => continue,
            Event::StreamEnd => return Err("empty".into()),
            ev => {
                let y = node(ev, &mut next)?;
                return match next()? {
                    Event::DocumentEnd | Event::StreamEnd => Ok(y),
                    _ => Err("more than one YAML document".into()),
                };
            }
        }
    }
}

/// `strtoll(s, _, 0)` accepting the whole string: decimal, `0x` hex, leading-`0` octal.
fn c_integer(s: &str) -> Option<i64> {
    let t = s.trim_start();
    let (neg, body) = match t.as_bytes().first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    };
    let (radix, digits) = if let Some(h) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        (16, h)
    } else if body.len() > 1 && body.starts_with('0') {
        (8, &body[1..])
    } else {
        (10, body)
    };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let v = i128::from_str_radix(digits, radix).ok()?;
    i64::try_from(if neg { -v } else { v }).ok()
}

/// `strtod` accepting the whole string, and YAML's `.inf` / `.nan` spellings.
fn c_double(s: &str) -> Option<f64> {
    let t = s.trim_start();
    match t {
        ".nan" | ".NaN" | ".NAN" => return Some(f64::NAN),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => return Some(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => return Some(f64::NEG_INFINITY),
        _ => {}
    }
    if t.is_empty()
        || !t
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'+' | b'-'))
    {
        return None;
    }
    t.parse::<f64>().ok()
}

impl Yaml {
    /// A scalar's value as `rcl_yaml_param_parser`'s `get_value` types it: bool words,
    /// then an integer, then a double, else a string; quoted or `!!str` is a string.
    fn scalar(text: &str, typed: bool) -> ParameterValue {
        if typed {
            match text {
                "Y" | "y" | "yes" | "Yes" | "YES" | "true" | "True" | "TRUE" | "on" | "On" | "ON" => {
                    return ParameterValue::Boolean(true)
                }
                "N" | "n" | "no" | "No" | "NO" | "false" | "False" | "FALSE" | "off" | "Off" | "OFF" => {
                    return ParameterValue::Boolean(false)
                }
                _ => {}
            }
            if let Some(i) = c_integer(text) {
                return ParameterValue::Integer(i);
            }
            if let Some(d) = c_double(text) {
                return ParameterValue::Double(d);
            }
        }
        ParameterValue::String(text.to_string())
    }

    /// The parameter value of a scalar or a sequence of scalars of one type (rcl: "Sequence
    /// should be of same type").
    fn parameter(&self) -> Result<ParameterValue, String> {
        match self {
            Yaml::Scalar { text, typed } => Ok(Yaml::scalar(text, *typed)),
            Yaml::Map(_) => Err("a mapping is not a parameter value".into()),
            Yaml::Seq(items) => {
                let vals = items
                    .iter()
                    .map(|i| match i {
                        Yaml::Scalar { text, typed } => Ok(Yaml::scalar(text, *typed)),
                        _ => Err("a sequence of parameter values holds scalars only".to_string()),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let same = |f: fn(&ParameterValue) -> bool| vals.iter().all(f);
                if vals.is_empty() {
                    Err("an empty sequence has no type".into())
                } else if same(|v| matches!(v, ParameterValue::Boolean(_))) {
                    Ok(ParameterValue::BooleanArray(
                        vals.iter()
                            .map(|v| matches!(v, ParameterValue::Boolean(true)))
                            .collect(),
                    ))
                } else if same(|v| matches!(v, ParameterValue::Integer(_))) {
                    Ok(ParameterValue::IntegerArray(
                        vals.iter()
                            .map(|v| if let ParameterValue::Integer(i) = v { *i } else { 0 })
                            .collect(),
                    ))
                } else if same(|v| matches!(v, ParameterValue::Double(_))) {
                    Ok(ParameterValue::DoubleArray(
                        vals.iter()
                            .map(|v| if let ParameterValue::Double(d) = v { *d } else { 0.0 })
                            .collect(),
                    ))
                } else if same(|v| matches!(v, ParameterValue::String(_))) {
                    Ok(ParameterValue::StringArray(
                        vals.into_iter()
                            .map(|v| {
                                if let ParameterValue::String(s) = v {
                                    s
                                } else {
                                    String::new()
                                }
                            })
                            .collect(),
                    ))
                } else {
                    Err("sequence should be of same type".into())
                }
            }
        }
    }
}

/// Reads a params file in the ROS parameters format: node-name keys (absolute or not, with
/// `*`/`**`, nested keys joined by `/` as namespaces) above `ros__parameters`, under which
/// nested mappings join their keys with `.`.
fn parse_params_file(path: &Path) -> Result<Vec<ParamEntry>, RosArgsError> {
    let text = std::fs::read_to_string(path).map_err(|source| RosArgsError::ParamsFileRead {
        path: path.into(),
        source,
    })?;
    let err = |reason: String| RosArgsError::ParamsFile {
        path: path.into(),
        reason,
    };
    let root = parse_yaml(&text).map_err(err)?;
    let Yaml::Map(nodes) = root else {
        return Err(err("the top level must map node names to their parameters".into()));
    };
    let origin = format!("--params-file {}", path.display());
    let mut out = Vec::new();
    fn nodes_in(ns: &str, entries: &[(String, Yaml)], origin: &str, out: &mut Vec<ParamEntry>) -> Result<(), String> {
        for (k, v) in entries {
            if k == "ros__parameters" {
                if ns.is_empty() {
                    return Err("ros__parameters must be under a node name".into());
                }
                let Yaml::Map(params) = v else {
                    return Err(format!("{ns}: ros__parameters must be a mapping"));
                };
                let node = if ns.starts_with('/') {
                    ns.to_string()
                } else {
                    format!("/{ns}")
                };
                let shared = node.contains('*');
                params_in(&node, "", params, origin, shared, out)?;
            } else {
                let Yaml::Map(inner) = v else {
                    return Err(format!("{k:?}: a node name must map to ros__parameters"));
                };
                let child = if ns.is_empty() {
                    k.clone()
                } else {
                    format!("{}/{}", ns.trim_end_matches('/'), k.trim_start_matches('/'))
                };
                nodes_in(&child, inner, origin, out)?;
            }
        }
        Ok(())
    }
    fn params_in(
        node: &str,
        prefix: &str,
        entries: &[(String, Yaml)],
        origin: &str,
        shared: bool,
        out: &mut Vec<ParamEntry>,
    ) -> Result<(), String> {
        for (k, v) in entries {
            let name = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                Yaml::Map(inner) => params_in(node, &name, inner, origin, shared, out)?,
                other => out.push(ParamEntry {
                    node: node.to_string(),
                    value: other.parameter().map_err(|e| format!("{node}: {name}: {e}"))?,
                    name,
                    origin: origin.to_string(),
                    cli: false,
                    shared,
                }),
            }
        }
        Ok(())
    }
    nodes_in("", &nodes, &origin, &mut out).map_err(err)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;

    fn args(a: &[&str]) -> Result<(Vec<String>, RosArgs), RosArgsError> {
        split(std::iter::once("helicoid").chain(a.iter().copied()).map(String::from))
    }

    fn cfg() -> NodeConfig {
        NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()
    }

    #[test]
    fn ros_arguments_are_separated_from_the_programs_own() {
        let (own, ros) = args(&[
            "run",
            "--ros-args",
            "-r",
            "__ns:=/hex1",
            "--",
            "--duration",
            "3",
            "--ros-args",
            "-p",
            "ipc.prefix:=x_",
        ])
        .unwrap();
        assert_eq!(own, ["helicoid", "run", "--duration", "3"]);
        assert_eq!(ros.remaps[0].remap, Remap::Namespace("/hex1".into()));
        assert_eq!(ros.params.len(), 1);
        // Nothing but `--ros-args`: no ROS argument.
        let (own, ros) = args(&["run", "--ros-args"]).unwrap();
        assert_eq!(own, ["helicoid", "run"]);
        assert!(ros.is_empty());
    }

    #[test]
    fn values_are_typed_as_rcl_types_them() {
        let v = |s: &str| parse_yaml(s).and_then(|y| y.parameter()).unwrap();
        assert_eq!(v("true"), ParameterValue::Boolean(true));
        assert_eq!(v("yes"), ParameterValue::Boolean(true));
        assert_eq!(v("Off"), ParameterValue::Boolean(false));
        assert_eq!(v("'true'"), ParameterValue::String("true".into()));
        assert_eq!(v("!!str 3"), ParameterValue::String("3".into()));
        assert_eq!(v("3"), ParameterValue::Integer(3));
        assert_eq!(v("0x10"), ParameterValue::Integer(16));
        assert_eq!(v("010"), ParameterValue::Integer(8));
        assert_eq!(v("-2.5e-1"), ParameterValue::Double(-0.25));
        assert_eq!(v("1."), ParameterValue::Double(1.0));
        assert!(matches!(v(".nan"), ParameterValue::Double(d) if d.is_nan()));
        assert_eq!(v("hex1_"), ParameterValue::String("hex1_".into()));
        assert_eq!(v("[1, 2]"), ParameterValue::IntegerArray(vec![1, 2]));
        assert_eq!(v("[a, 'b']"), ParameterValue::StringArray(vec!["a".into(), "b".into()]));
        assert!(parse_yaml("[1, a]").and_then(|y| y.parameter()).is_err());
        assert!(parse_yaml("{a: 1}").and_then(|y| y.parameter()).is_err());
    }

    #[test]
    fn parameters_apply_with_their_precedence_and_checks() {
        let dir = std::env::temp_dir().join(format!("helicoid-ros-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    legs: {defaults: {mu: 0.4}}\n    some_other_nodes_param: 1\n\
             hex1:\n  legs:\n    ros__parameters:\n      control.hold_ms: 50.0\n      legs.lf.mu: 0.2\n\
             /hex2/legs:\n  ros__parameters:\n    control.hold_ms: 1.0\n",
        )
        .unwrap();
        let fs = f.to_str().unwrap();
        let (_, ros) = args(&[
            "--ros-args",
            "-r",
            "__ns:=/hex1",
            "-r",
            "__node:=legs",
            "--params-file",
            fs,
            "-p",
            "legs.defaults.mu:=0.3",
            "-p",
            "control.rate_hz:=500.0",
        ])
        .unwrap();
        let (c, warnings) = ros.apply_with_warnings(cfg()).unwrap();
        assert_eq!(c.ros.fully_qualified_name(), "/hex1/legs");
        assert_eq!(c.legs.defaults.mu, 0.3, "-p beats the params file");
        assert_eq!(c.control.hold_ms, 50.0, "the node's own key applies, /hex2's does not");
        assert_eq!(c.legs.list[0].mu, Some(0.2));
        assert_eq!(c.control.rate_hz, 500.0, "restart-only fields can be set at start");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("some_other_nodes_param"), "{warnings:?}");

        let e = |a: &[&str]| args(a).and_then(|(_, r)| r.apply(cfg())).unwrap_err().to_string();
        assert_eq!(
            e(&["--ros-args", "-p", "legs.defaults.mu:=20.0"]),
            "-p legs.defaults.mu:=20.0: legs.defaults.mu = 20: legs.list[0] (lf): mu = 20.0 is outside [0.001, 10.0]"
        );
        assert_eq!(
            e(&["--ros-args", "-p", "nope:=1"]),
            "-p nope:=1: nope: no such parameter"
        );
        assert_eq!(
            e(&["--ros-args", "-p", "legs.defaults.mu:=1"]),
            "-p legs.defaults.mu:=1: legs.defaults.mu is a double, not an integer"
        );
        assert!(e(&["--ros-args", "--params-file", "/nonexistent/p.yaml"]).starts_with("couldn't read params file"));
        std::fs::write(&f, "ros__parameters: {a: 1}\n").unwrap();
        assert!(e(&["--ros-args", "--params-file", fs]).contains("must be under a node name"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn node_patterns_match_as_rclcpp_matches() {
        assert!(node_pattern_matches("/**", "/hex1/legs"));
        assert!(node_pattern_matches("/**", "/legs"));
        assert!(node_pattern_matches("/*/legs", "/hex1/legs"));
        assert!(!node_pattern_matches("/*/legs", "/legs"));
        assert!(node_pattern_matches("/**/legs", "/legs"));
        assert!(!node_pattern_matches("/legs", "/hex1/legs"));
        assert!(node_pattern_matches("/hex1/*", "/hex1/legs"));
    }

    #[test]
    fn unknown_and_refused_arguments_name_themselves() {
        let e = |a: &[&str]| args(a).unwrap_err().to_string();
        assert_eq!(
            e(&["--ros-args", "--foo", "bar"]),
            "found unknown ROS arguments: '--foo', 'bar'"
        );
        assert_eq!(
            e(&["--ros-args", "-r"]),
            "couldn't parse trailing -r flag: no remap rule found"
        );
        assert!(e(&["--ros-args", "-e", "/x"]).contains("does not support SROS2"));
        assert!(e(&["--ros-args", "--log-level", "loud"]).contains("not a valid severity level"));
        assert!(e(&["--ros-args", "-p", "a.b"]).contains("no ':='"));
    }

    #[test]
    fn log_levels_build_a_tracing_filter() {
        let (_, ros) = args(&["--ros-args", "--log-level", "debug", "--log-level", "rustdds:=warn"]).unwrap();
        assert_eq!(
            ros.log_filter("info", "helicoid").unwrap(),
            "debug,rustdds=error,ros2_client=warn,ros2_client::distributions=error,rustdds=warn"
        );
        let (_, ros) = args(&[
            "--ros-args",
            "--log-level",
            "hex1.legs:=WARN",
            "--disable-external-lib-logs",
        ])
        .unwrap();
        assert_eq!(
            ros.log_filter("info", "hex1.legs").unwrap(),
            "warn,rustdds=off,ros2_client=off,iceoryx2=off"
        );
        assert_eq!(
            args(&["--ros-args", "-p", "a:=1"]).unwrap().1.log_filter("info", "x"),
            None
        );
        let (_, ros) = args(&["--ros-args", "--disable-rosout-logs", "--log-file-name", "x"]).unwrap();
        assert_eq!(ros.rosout_logs, Some(false));
        assert_eq!(ros.warnings.len(), 1);
        // The deprecated bare remap rule, with rcl's warning.
        let (own, ros) = args(&["run", "foot_forces:=forces"]).unwrap();
        assert_eq!(own, ["helicoid", "run"]);
        assert_eq!(ros.remaps.len(), 1);
        assert!(ros.warnings[0].contains("deprecated"));
    }
}
