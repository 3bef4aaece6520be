//! The node's YAML configuration: one serde struct per section, unknown fields
//! refused, validated once at load. Each field's unit, range, doc line and whether it is
//! live are stated once, in the configuration table [`helicoid_config::schema::FIELDS`]:
//! [`NodeConfig::validate`] checks its ranges, [`NodeConfig::restart_fields_differ`] its
//! restart-only fields, [`crate::params`] serves it as ROS 2 parameters.
//!
//! Hot reload: [`NodeConfig::live`] is the part that may change while running
//! (friction, force limits, safety factor, allocator settings, input timeouts);
//! [`NodeConfig::restart_fields_differ`] names the first field whose change needs a
//! restart (rate, legs, service names, ROS settings, real-time options).
//!
//! ```
//! use helicoid_node::config::NodeConfig;
//! let cfg = NodeConfig::from_yaml(helicoid_node::config::DEFAULT_CONFIG).unwrap();
//! assert_eq!(cfg.control.rate_hz, 1000.0);
//! assert_eq!(cfg.legs.names().len(), 6);
//! let err = NodeConfig::from_yaml("control: {rate_hz: -5}\nlegs: {list: [{name: a}]}").unwrap_err();
//! assert_eq!(err.to_string(), "control.rate_hz = -5.0 is outside [1.0, 10000.0]");
//! ```

use crate::ros_config::RosConfig;
use helicoid::{Contact, Name};
use helicoid_config::schema;
use helicoid_qp::AllocatorConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use helicoid_config::control::Trigger;
pub use helicoid_config::{first_duplicate_name, ContactDefaults, Overrides};

/// The configuration a new user runs (`config/hexapod.yaml`), embedded in the binary.
pub const DEFAULT_CONFIG: &str = include_str!("../../../config/hexapod.yaml");

/// Why a configuration was refused. `Display` is one line naming the YAML key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// YAML syntax or schema (unknown field, wrong type).
    #[error("{0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value out of its range (the configuration table's, [`schema::FIELDS`]).
    #[error(transparent)]
    Range(#[from] schema::RangeError),
    /// A leg's parameters that no contact may have (the core library's check).
    #[error("{key}: {}", .source.without_site())]
    Leg {
        /// Dotted YAML key, with the leg's name.
        key: String,
        /// The core library's error, about contact `i` of the configured set.
        source: helicoid::InputError,
    },
    /// Any other invalid value.
    #[error("{key}: {message}")]
    Invalid {
        /// Dotted YAML key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A `--set` override that the configuration does not take (unknown key, wrong type).
    #[error("--set {key}: {source}")]
    Override {
        /// The override's dotted key.
        key: String,
        /// Why the configuration with it applied does not deserialise.
        source: serde_norway::Error,
    },
    /// A `--set` override whose key path runs through a value or past a list's end.
    #[error("--set {key}: {message}")]
    OverridePath {
        /// The override's dotted key.
        key: String,
        /// What is in the way.
        message: String,
    },
    /// Allocator settings.
    #[error(transparent)]
    Allocator(#[from] helicoid_qp::ConfigError),
    /// ROS settings.
    #[error(transparent)]
    Ros(#[from] crate::ros_config::RosConfigError),
}

/// The whole node configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// The fixed-rate loop and its input handling.
    #[serde(default)]
    pub control: ControlConfig,
    /// The robot's legs (contacts) in payload order, with friction and limits.
    pub legs: LegsConfig,
    /// Allocator settings (live).
    #[serde(default)]
    pub allocator: AllocatorConfig,
    /// iceoryx2 services.
    #[serde(default)]
    pub ipc: IpcConfig,
    /// ROS 2 output.
    #[serde(default)]
    pub ros: RosConfig,
    /// Real-time setup of the loop thread.
    #[serde(default)]
    pub realtime: RealtimeConfig,
}

/// The loop and its input handling.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// What wakes the loop: `input` (default) or `timer`, see [`Trigger`]. Restart to change.
    pub trigger: Trigger,
    /// Loop rate, Hz, in [1, 10000]: the timer's rate, and in `input` mode the lowest rate
    /// (a tick at the latest 1.25 periods after the previous one). Restart to change.
    pub rate_hz: f64,
    /// A sample older than this (by its stamp), or no new sample for this long,
    /// is not fresh: status `input_timeout`. ms, in [1, 10000]. Live.
    pub input_timeout_ms: f64,
    /// After the timeout the last forces are held this long, ms, in [0, 10000]. Live.
    pub hold_ms: f64,
    /// Then they ramp linearly to zero over this long, ms, in [0, 10000]. Live.
    pub ramp_ms: f64,
    /// A sample stamped further than this in the future is rejected, ms, in [0, 1000].
    /// Live.
    pub future_tolerance_ms: f64,
    /// Loop statistics are handed to the diagnostics every this many ms, in [10, 10000].
    pub stats_period_ms: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            trigger: Trigger::Input,
            rate_hz: 1000.0,
            input_timeout_ms: 50.0,
            hold_ms: 100.0,
            ramp_ms: 400.0,
            future_tolerance_ms: 5.0,
            stats_period_ms: 200.0,
        }
    }
}

/// One leg: its name and optional overrides of the defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegConfig {
    /// Leg name (up to 23 bytes), used in messages. Restart to change.
    pub name: String,
    /// Overrides `legs.defaults.mu`.
    #[serde(default)]
    pub mu: Option<f64>,
    /// Overrides `legs.defaults.friction_safety`.
    #[serde(default)]
    pub friction_safety: Option<f64>,
    /// Overrides `legs.defaults.normal_min`, N.
    #[serde(default)]
    pub normal_min: Option<f64>,
    /// Overrides `legs.defaults.normal_max`, N.
    #[serde(default)]
    pub normal_max: Option<f64>,
}

/// The legs section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegsConfig {
    /// Defaults for every leg.
    #[serde(default)]
    pub defaults: ContactDefaults,
    /// The legs in payload order (contact i of the input is leg i): 1 to 8 of them.
    pub list: Vec<LegConfig>,
}

impl LegsConfig {
    /// The leg names, in order.
    pub fn names(&self) -> Vec<String> {
        self.list.iter().map(|l| l.name.clone()).collect()
    }
}

/// iceoryx2 services.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// Input service of payload version 1 (`helicoid::ContactState`, 584 bytes): an iceoryx2
    /// service name, 1 to 200 characters without whitespace. Restart to change.
    pub contact_state_service: String,
    /// Input service of payload version 2 (`helicoid::ContactStateV2`, 1480 bytes: per-tick
    /// normal-force ranges and leg Jacobians with joint-torque limits): an iceoryx2 service
    /// name, 1 to 200 characters without whitespace, distinct from the other two services.
    /// The node subscribes to both inputs and takes the newer sample (by `stamp_ns`) when
    /// both bring one in a tick. Restart to change.
    pub contact_state_v2_service: String,
    /// Output service (ForceSetpoints) for local zero-copy consumers. Restart to change.
    pub foot_forces_service: String,
    /// iceoryx2 global prefix (isolates test runs); none = iceoryx2's default.
    pub prefix: Option<String>,
}

impl Default for IpcConfig {
    fn default() -> Self {
        IpcConfig {
            contact_state_service: helicoid_ipc::DEFAULT_CONTACT_STATE_SERVICE.to_owned(),
            contact_state_v2_service: helicoid_ipc::DEFAULT_CONTACT_STATE_V2_SERVICE.to_owned(),
            foot_forces_service: helicoid_ipc::DEFAULT_FOOT_FORCES_SERVICE.to_owned(),
            prefix: None,
        }
    }
}

/// Real-time setup of the loop thread. Each step warns and carries on when the
/// system refuses it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeConfig {
    /// mlockall(MCL_CURRENT | MCL_FUTURE) at start.
    pub lock_memory: bool,
    /// SCHED_FIFO priority of the loop thread, 1 to 99; 0 leaves the scheduler alone.
    pub priority: u8,
    /// CPU the loop thread is pinned to; none leaves affinity alone.
    pub cpu: Option<usize>,
    /// Timer slack of the loop thread, ns, in [1, 1e6]; none leaves the default (50 µs).
    pub timer_slack_ns: Option<u64>,
    /// Busy-wait this long before each deadline after sleeping, µs, in [0, 500]:
    /// trades CPU for wake-up jitter.
    pub spin_us: f64,
}

impl Default for RealtimeConfig {
    fn default() -> Self {
        RealtimeConfig {
            lock_memory: false,
            priority: 0,
            cpu: None,
            timer_slack_ns: Some(1),
            spin_us: 0.0,
        }
    }
}

/// The parameters the loop can take over while running.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Live {
    /// Per-leg friction and limits, as validated contacts (positions come per tick).
    pub legs: [Contact; helicoid::DEFAULT_CAPACITY],
    /// Number of legs.
    pub leg_count: usize,
    /// Allocator settings.
    pub allocator: AllocatorConfig,
    /// Loop input handling (rate and stats period are ignored here).
    pub control: ControlConfig,
}

/// A change of the live parameters on its way to the loop: the [`Live`] values and the
/// allocator settings made ready for them ([`helicoid_qp::PreparedSettings`]), built off the real-time
/// thread by the one that validated the change, taken by [`crate::controller::Controller::apply_update`]
/// without allocating. Cloning or dropping one allocates or frees.
#[derive(Clone, Debug)]
pub struct LiveUpdate {
    pub(crate) live: Live,
    pub(crate) settings: helicoid_qp::PreparedSettings,
}

impl LiveUpdate {
    /// The update to `live`. Not real-time safe (allocates). An error is an allocator
    /// setting out of range.
    pub fn new(live: &Live) -> Result<LiveUpdate, helicoid_qp::SetupError> {
        Ok(LiveUpdate {
            live: *live,
            settings: helicoid_qp::PreparedSettings::new(&live.allocator, live.leg_count)?,
        })
    }

    /// The live values it carries.
    pub fn live(&self) -> &Live {
        &self.live
    }
}

impl NodeConfig {
    /// Parses and validates YAML.
    pub fn from_yaml(text: &str) -> Result<NodeConfig, ConfigError> {
        NodeConfig::from_yaml_with(text, &[])
    }

    /// Parses YAML, applies `overrides` in order to the parsed tree, then deserialises
    /// (unknown fields refused) and validates. An error that only the overrides bring is
    /// [`ConfigError::Override`] naming the first such override's key; an error of the file
    /// itself is reported as without overrides (with its line and column).
    pub fn from_yaml_with(text: &str, overrides: &[Override]) -> Result<NodeConfig, ConfigError> {
        let cfg: NodeConfig = if overrides.is_empty() {
            serde_norway::from_str(text)?
        } else {
            let mut tree: serde_norway::Value = serde_norway::from_str(text)?;
            for o in overrides {
                o.apply(&mut tree)?;
            }
            serde_norway::from_value(tree).map_err(|e| Override::blame(text, overrides, e))?
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<NodeConfig, ConfigError> {
        NodeConfig::load_with(path, &[])
    }

    /// Reads a file, applies `overrides` and validates (see [`NodeConfig::from_yaml_with`]).
    pub fn load_with(path: &Path, overrides: &[Override]) -> Result<NodeConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        NodeConfig::from_yaml_with(&text, overrides)
    }

    /// The configuration as a YAML tree (what the configuration table's checks read).
    pub fn tree(&self) -> serde_norway::Value {
        // NodeConfig is plain data (numbers, strings, options, lists): serialising cannot
        // fail; a failure would be a bug, reported as an empty tree.
        serde_norway::to_value(self).unwrap_or(serde_norway::Value::Null)
    }

    /// Checks every field: the ranges of the configuration table ([`schema::check_ranges`]),
    /// then the legs, the allocator, the ROS names and the services.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_tree(&self.tree())
    }

    /// [`validate`](Self::validate) with `tree`, the YAML tree this configuration was
    /// deserialised from (or its [`tree`](Self::tree)), read by the table's range checks.
    pub(crate) fn validate_tree(&self, tree: &serde_norway::Value) -> Result<(), ConfigError> {
        schema::check_ranges(tree)?;
        if self.legs.list.is_empty() || self.legs.list.len() > helicoid::DEFAULT_CAPACITY {
            return Err(ConfigError::Invalid {
                key: "legs.list".into(),
                message: format!(
                    "{} legs; 1 to {} are supported",
                    self.legs.list.len(),
                    helicoid::DEFAULT_CAPACITY
                ),
            });
        }
        if let Some(i) = first_duplicate_name(self.legs.list.iter().map(|l| l.name.as_str())) {
            return Err(ConfigError::Invalid {
                key: format!("legs.list[{i}].name"),
                message: format!("duplicate name {:?}", self.legs.list[i].name),
            });
        }
        for (i, leg) in self.legs.list.iter().enumerate() {
            // The leg's parameters are `legs.<name>.<field>` (crate::params).
            let token = !leg.name.is_empty()
                && leg.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !leg.name.starts_with(|c: char| c.is_ascii_digit());
            if !token || leg.name == "defaults" || leg.name == "list" {
                return Err(ConfigError::Invalid {
                    key: format!("legs.list[{i}].name"),
                    message: format!(
                        "{:?}: a leg name is letters, digits and '_', not starting with a digit, \
                         and not \"defaults\" or \"list\" (it names the ROS parameters legs.<name>.*)",
                        leg.name
                    ),
                });
            }
        }
        self.leg_contacts()?;
        self.allocator.validate()?;
        // The ranges of `ros:` are checked above.
        self.ros.validate_names()?;
        for (key, name) in [
            ("ipc.contact_state_service", &self.ipc.contact_state_service),
            ("ipc.contact_state_v2_service", &self.ipc.contact_state_v2_service),
            ("ipc.foot_forces_service", &self.ipc.foot_forces_service),
        ] {
            if name.is_empty() || name.len() > 200 || name.chars().any(|ch| ch.is_whitespace() || ch.is_control()) {
                return Err(ConfigError::Invalid {
                    key: key.into(),
                    message: format!("{name:?} is not a valid service name"),
                });
            }
        }
        if self.ipc.contact_state_service == self.ipc.foot_forces_service {
            return Err(ConfigError::Invalid {
                key: "ipc.foot_forces_service".into(),
                message: "must differ from ipc.contact_state_service".into(),
            });
        }
        for (other_key, other) in [
            ("ipc.contact_state_service", &self.ipc.contact_state_service),
            ("ipc.foot_forces_service", &self.ipc.foot_forces_service),
        ] {
            if self.ipc.contact_state_v2_service == *other {
                return Err(ConfigError::Invalid {
                    key: "ipc.contact_state_v2_service".into(),
                    message: format!("must differ from {other_key}"),
                });
            }
        }
        Ok(())
    }

    /// The legs as validated contacts (positions zero, in stance), in order.
    pub fn leg_contacts(&self) -> Result<Vec<Contact>, ConfigError> {
        let d = &self.legs.defaults;
        self.legs
            .list
            .iter()
            .enumerate()
            .map(|(i, leg)| {
                let key = format!("legs.list[{i}]");
                let name = Name::new(&leg.name).ok_or_else(|| ConfigError::Invalid {
                    key: format!("{key}.name"),
                    message: format!("longer than {} bytes", helicoid::contact::NAME_CAPACITY),
                })?;
                let overrides = [leg.mu, leg.friction_safety, leg.normal_min, leg.normal_max];
                d.contact(
                    i,
                    name,
                    nalgebra::Vector3::zeros(),
                    nalgebra::Vector3::z(),
                    true,
                    overrides,
                )
                .map_err(|source| ConfigError::Leg {
                    key: format!("{key} ({})", leg.name),
                    source,
                })
            })
            .collect()
    }

    /// The live part of this configuration. Call on a validated config.
    pub fn live(&self) -> Result<Live, ConfigError> {
        let legs = self.leg_contacts()?;
        let mut arr = [Contact::at("", nalgebra::Vector3::zeros()).map_err(|e| ConfigError::Invalid {
            key: "legs".into(),
            message: e.to_string(),
        })?; helicoid::DEFAULT_CAPACITY];
        arr[..legs.len()].copy_from_slice(&legs);
        Ok(Live {
            legs: arr,
            leg_count: legs.len(),
            allocator: self.allocator,
            control: self.control,
        })
    }

    /// The first field that differs from `running` and needs a restart, if any: the
    /// configuration table's restart-only fields ([`schema::first_restart_difference`]).
    pub fn restart_fields_differ(&self, running: &NodeConfig) -> Option<&'static str> {
        schema::first_restart_difference(&self.tree(), &running.tree())
    }
}

/// One `--set key.path=value` of `helicoid run` and `helicoid check-config`: `value` (YAML:
/// `0.3`, `true`, `name`, `"123"` for a string of digits, `[1, 2]`, `{a: 1}`; empty is null)
/// replaces the node at the dotted `key.path` of the configuration's YAML tree before it is
/// deserialised, so unknown keys and bad values are refused as in the file. Missing sections
/// are created. A leg's field is named after the leg, as its ROS 2 parameter
/// (`legs.lm.mu=0.3` for the entry of `legs.list` named `lm`); `legs.list.1.mu` is refused
/// with the name to use.
///
/// ```
/// use helicoid_node::config::{NodeConfig, Override, DEFAULT_CONFIG};
/// let mu: Override = "legs.defaults.mu=0.3".parse().unwrap();
/// let prefix: Override = "ipc.prefix=test_".parse().unwrap();
/// let cfg = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[mu, prefix]).unwrap();
/// assert_eq!(cfg.legs.defaults.mu, 0.3);
/// assert_eq!(cfg.ipc.prefix.as_deref(), Some("test_"));
/// let typo: Override = "control.rate=5".parse().unwrap();
/// let err = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[typo]).unwrap_err();
/// assert!(err.to_string().starts_with("--set control.rate: unknown field `rate`"), "{err}");
/// let leg: Override = "legs.lm.mu=0.3".parse().unwrap();
/// assert_eq!(NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[leg]).unwrap().legs.list[1].mu, Some(0.3));
/// let by_index: Override = "legs.list.1.mu=0.3".parse().unwrap();
/// let err = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[by_index]).unwrap_err();
/// assert_eq!(err.to_string(), "--set legs.list.1.mu: a leg is addressed by its name: use legs.lm.mu");
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    key: String,
    value: serde_norway::Value,
}

/// Why a `--set` argument is not `key.path=value`.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    /// No `=`, or an empty key or key segment.
    #[error("{0:?} is not key.path=value")]
    Syntax(String),
    /// The value is not YAML.
    #[error("{key}: value {text:?} is not YAML: {source}")]
    Value {
        /// The dotted key.
        key: String,
        /// The value as given.
        text: String,
        /// The YAML parser's error.
        source: serde_norway::Error,
    },
}

impl std::str::FromStr for Override {
    type Err = OverrideError;

    fn from_str(arg: &str) -> Result<Override, OverrideError> {
        let (key, text) = arg.split_once('=').ok_or_else(|| OverrideError::Syntax(arg.into()))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(OverrideError::Syntax(arg.into()));
        }
        let value = serde_norway::from_str(text).map_err(|source| OverrideError::Value {
            key: key.into(),
            text: text.into(),
            source,
        })?;
        Ok(Override { key: key.into(), value })
    }
}

impl Override {
    /// The dotted key.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// Sets the node at the key in `tree` to the value. A leg's field is `legs.<leg>.<field>`
    /// (as its ROS 2 parameter); `legs.list.<i>...` is refused with the name to use.
    fn apply(&self, tree: &mut serde_norway::Value) -> Result<(), ConfigError> {
        use serde_norway::Value;
        let path_error = |message: String| ConfigError::OverridePath {
            key: self.key.clone(),
            message,
        };
        let names: Vec<String> = schema::value_at(tree, "legs.list")
            .and_then(Value::as_sequence)
            .map(|l| {
                l.iter()
                    .filter_map(|e| e.get("name").and_then(Value::as_str).map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default();
        if let Some(rest) = self.key.strip_prefix("legs.list.") {
            let (index, field) = rest.split_once('.').unwrap_or((rest, "<field>"));
            let leg = index.parse::<usize>().ok().and_then(|i| names.get(i));
            return Err(path_error(match leg {
                Some(leg) => format!("a leg is addressed by its name: use legs.{leg}.{field}"),
                None => format!(
                    "a leg is addressed by its name: use legs.<name>.{field} (legs: {})",
                    names.join(", ")
                ),
            }));
        }
        if let Some((leg, field)) = schema::leg_field(&self.key) {
            let entry = tree
                .get_mut("legs")
                .and_then(|l| l.get_mut("list"))
                .and_then(Value::as_sequence_mut)
                .and_then(|l| {
                    l.iter_mut()
                        .find(|e| e.get("name").and_then(Value::as_str) == Some(leg))
                })
                .and_then(Value::as_mapping_mut)
                .ok_or_else(|| path_error(format!("no leg is named {leg:?} (legs: {})", names.join(", "))))?;
            entry.insert(Value::String(field.into()), self.value.clone());
            return Ok(());
        }
        let mut node = tree;
        let mut walked = 0;
        for seg in self.key.split('.') {
            if node.is_null() {
                *node = Value::Mapping(Default::default());
            }
            let here = &self.key[..walked.max(1) - 1];
            node = match node {
                Value::Mapping(m) => m.entry(Value::String(seg.into())).or_insert(Value::Null),
                Value::Sequence(list) => {
                    let len = list.len();
                    match seg.parse::<usize>().ok().and_then(|i| list.get_mut(i)) {
                        Some(v) => v,
                        None => {
                            return Err(ConfigError::OverridePath {
                                key: self.key.clone(),
                                message: format!("{here} is a list of {len}: {seg:?} is not an index in it"),
                            })
                        }
                    }
                }
                _ => {
                    return Err(ConfigError::OverridePath {
                        key: self.key.clone(),
                        message: format!("{here} is a value, not a section"),
                    })
                }
            };
            walked += seg.len() + 1;
        }
        *node = self.value.clone();
        Ok(())
    }

    /// The error to report when `text` with `overrides` applied does not deserialise
    /// (`err`): the file's own error if it has one, else the first override after which
    /// the tree stops deserialising.
    fn blame(text: &str, overrides: &[Override], err: serde_norway::Error) -> ConfigError {
        if let Err(e) = serde_norway::from_str::<NodeConfig>(text) {
            return e.into();
        }
        let Ok(mut tree) = serde_norway::from_str::<serde_norway::Value>(text) else {
            return err.into();
        };
        for o in overrides {
            if o.apply(&mut tree).is_err() {
                break;
            }
            if let Err(source) = serde_norway::from_value::<NodeConfig>(tree.clone()) {
                return ConfigError::Override {
                    key: o.key.clone(),
                    source,
                };
            }
        }
        err.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_leg_names_its_key_and_keeps_the_core_error_as_source() {
        let err = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &["legs.lm.mu=-0.2".parse().unwrap()]).unwrap_err();
        assert!(matches!(err, ConfigError::Leg { .. }), "{err:?}");
        assert!(err.to_string().starts_with("legs.list[1] ("), "{err}");
        assert!(!err.to_string().contains("contact 1:"), "{err}");
        let source = std::error::Error::source(&err).and_then(|s| s.downcast_ref::<helicoid::InputError>());
        assert_eq!(
            source.and_then(|s| s.site()),
            Some(helicoid::Site::Contact(1)),
            "{err:?}"
        );
    }

    #[test]
    fn the_shipped_config_is_valid() {
        let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        let live = cfg.live().unwrap();
        assert_eq!(live.leg_count, 6);
        assert!(cfg.restart_fields_differ(&cfg).is_none());
    }

    #[test]
    fn errors_name_the_key() {
        let base = DEFAULT_CONFIG.to_owned();
        let e = NodeConfig::from_yaml(&base.replace("mu: 0.6", "mu: -1")).unwrap_err();
        assert_eq!(e.to_string(), "legs.list[0] (lf): mu = -1.0 must be greater than 0");
    }

    fn set(arg: &str) -> Override {
        arg.parse().unwrap()
    }

    #[test]
    fn overrides_apply_before_deserialising() {
        let cfg = NodeConfig::from_yaml_with(
            DEFAULT_CONFIG,
            &[
                set("legs.lm.mu=0.2"),
                set("realtime.cpu=1"),
                set("ipc.prefix=\"123\""),
                set("allocator.exact={enabled: false}"),
                set("control.rate_hz=250"),
                set("control.rate_hz=500"),
            ],
        )
        .unwrap();
        assert_eq!(cfg.legs.list[1].mu, Some(0.2));
        assert_eq!(cfg.realtime.cpu, Some(1));
        assert_eq!(cfg.ipc.prefix.as_deref(), Some("123"));
        assert!(!cfg.allocator.exact.enabled);
        assert_eq!(cfg.control.rate_hz, 500.0, "the last override of a key wins");
        // A section the file leaves out is created.
        let cfg = NodeConfig::from_yaml_with("legs: {list: [{name: a}]}", &[set("control.hold_ms=7")]).unwrap();
        assert_eq!(cfg.control.hold_ms, 7.0);
    }

    #[test]
    fn the_trigger_is_input_unless_set_to_timer() {
        assert_eq!(
            NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap().control.trigger,
            Trigger::Input
        );
        let cfg = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[set("control.trigger=timer")]).unwrap();
        assert_eq!(cfg.control.trigger, Trigger::Timer);
        assert_eq!(cfg.control.trigger.as_str(), "timer");
        let e = NodeConfig::from_yaml_with(DEFAULT_CONFIG, &[set("control.trigger=sometimes")])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--set control.trigger: unknown variant `sometimes`, expected `input` or `timer`"),
            "{e}"
        );
    }

    #[test]
    fn bad_overrides_name_their_key() {
        let err = |o: &[Override]| NodeConfig::from_yaml_with(DEFAULT_CONFIG, o).unwrap_err().to_string();
        let e = err(&[set("control.rate_hz=250"), set("legs.defaults.muu=0.3")]);
        assert!(e.starts_with("--set legs.defaults.muu: unknown field `muu`"), "{e}");
        let e = err(&[set("control.rate_hz=fast")]);
        assert!(
            e.starts_with("--set control.rate_hz: invalid type: string \"fast\""),
            "{e}"
        );
        assert_eq!(
            err(&[set("control.rate_hz=-5")]),
            "control.rate_hz = -5.0 is outside [1.0, 10000.0]"
        );
        let e = err(&[set("control.rate_hz.x=1")]);
        assert_eq!(e, "--set control.rate_hz.x: control.rate_hz is a value, not a section");
        let e = err(&[set("legs.list.6.mu=1")]);
        assert_eq!(
            e,
            "--set legs.list.6.mu: a leg is addressed by its name: use legs.<name>.mu (legs: lf, lm, lr, rf, rm, rr)"
        );
        assert_eq!(
            err(&[set("legs.list.0.mu=1")]),
            "--set legs.list.0.mu: a leg is addressed by its name: use legs.lf.mu"
        );
        assert_eq!(
            err(&[set("legs.zz.mu=1")]),
            "--set legs.zz.mu: no leg is named \"zz\" (legs: lf, lm, lr, rf, rm, rr)"
        );
        let e = err(&[set("legs.lf.muu=1")]);
        assert!(e.starts_with("--set legs.lf.muu: unknown field `muu`"), "{e}");
        // The file's own error keeps its location.
        let e = NodeConfig::from_yaml_with("legs: {list: [{name: a}]}\nbogus: 1\n", &[set("control.hold_ms=7")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `bogus`") && e.contains("line 2"), "{e}");
        for bad in ["control.rate_hz", "=1", "control..rate_hz=1", ".a=1"] {
            assert!(
                matches!(bad.parse::<Override>(), Err(OverrideError::Syntax(_))),
                "{bad}"
            );
        }
        let e = "control.rate_hz=[1,".parse::<Override>().unwrap_err();
        assert!(
            matches!(&e, OverrideError::Value { key, .. } if key == "control.rate_hz"),
            "{e}"
        );
    }

    #[test]
    fn restart_fields_are_detected() {
        let a = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        let mut b = a.clone();
        b.legs.defaults.mu = 0.3;
        b.allocator.time_budget_us = 300.0;
        assert_eq!(b.restart_fields_differ(&a), None);
        b.control.rate_hz = 500.0;
        assert_eq!(b.restart_fields_differ(&a), Some("control.rate_hz"));
        b.control.rate_hz = a.control.rate_hz;
        b.control.trigger = Trigger::Timer;
        assert_eq!(b.restart_fields_differ(&a), Some("control.trigger"));
        let mut c = a.clone();
        c.legs.list.pop();
        assert_eq!(c.restart_fields_differ(&a), Some("legs.list"));
    }

    #[test]
    fn bad_configs_are_refused() {
        let cases = [
            (
                "unknown",
                "control: {rate: 5}\nlegs: {list: [{name: a}]}",
                "unknown field `rate`",
            ),
            ("no legs", "legs: {list: []}", "legs.list: 0 legs"),
            (
                "dup",
                "legs: {list: [{name: a}, {name: a}]}",
                "legs.list[1].name: duplicate name",
            ),
            (
                "limits",
                "legs: {list: [{name: a, normal_min: 9, normal_max: 1}]}",
                "legs.list[0] (a): normal_min = 9 N is greater than normal_max = 1 N",
            ),
            (
                "mu",
                "legs: {list: [{name: a, mu: .nan}]}",
                "legs.list[0] (a): mu is not finite",
            ),
            (
                "budget",
                "legs: {list: [{name: a}]}\nallocator: {time_budget_us: 0}",
                "allocator.time_budget_us = 0.0",
            ),
            (
                "prio",
                "legs: {list: [{name: a}]}\nrealtime: {priority: 120}",
                "realtime.priority = 120.0",
            ),
            (
                "services",
                "legs: {list: [{name: a}]}\nipc: {contact_state_service: x, foot_forces_service: x}",
                "ipc.foot_forces_service: must differ",
            ),
            (
                "v2 service = v1 service",
                "legs: {list: [{name: a}]}\nipc: {contact_state_service: x, contact_state_v2_service: x}",
                "ipc.contact_state_v2_service: must differ from ipc.contact_state_service",
            ),
            (
                "v2 service = output",
                "legs: {list: [{name: a}]}\nipc: {contact_state_v2_service: helicoid/foot_forces}",
                "ipc.contact_state_v2_service: must differ from ipc.foot_forces_service",
            ),
            (
                "v2 service name",
                "legs: {list: [{name: a}]}\nipc: {contact_state_v2_service: \"a b\"}",
                "ipc.contact_state_v2_service",
            ),
        ];
        for (what, text, needle) in cases {
            let e = NodeConfig::from_yaml(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{what}: {e}");
        }
    }
}
