//! The `ros:` section of the node configuration (re-exported by [`crate::ros`]).

use ros2_client::{
    qos::{History, WhenFull},
    Name, NodeName, QosProfile,
};
use serde::{Deserialize, Serialize};

use helicoid_config::schema;

use crate::ros_names::{expand_name, remap_name, NameKind, Remap, RemapRule};

// The limits of the `ros:` ranges are the configuration table's (helicoid_config::schema).
pub use helicoid_config::schema::{MAX_DOMAIN_ID, MAX_PUBLISH_RATE_HZ, MAX_SIDE_RATE_HZ};

/// An invalid `ros:` setting. Display: `ros.<key>: <reason>`, the key as written in YAML.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ros.{key}: {reason}")]
pub struct RosConfigError {
    /// The YAML key below `ros:`, e.g. `"domain_id"` or `"foot_forces_qos.depth"`.
    pub key: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl RosConfigError {
    fn new(key: &'static str, reason: impl Into<String>) -> Self {
        RosConfigError {
            key,
            reason: reason.into(),
        }
    }
}

/// DDS reliability of a topic.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Samples may be lost; `publish` never waits. A best-effort writer matches only
    /// best-effort readers (ROS 2 "sensor data" QoS): a subscriber with ROS 2's default
    /// QoS (reliable) receives nothing from it.
    BestEffort,
    /// Lost samples are repaired. Matches every subscriber, reliable or best effort (REP
    /// 2003: publishers of sensor data offer reliable). The writer never blocks: with keep
    /// last N it keeps the newest N samples, so a subscriber that stops acknowledging
    /// (a stopped process) misses samples instead of holding up the others.
    #[default]
    Reliable,
}

/// Who may read and write the node's ROS 2 parameters (the live fields of the YAML;
/// [`crate::params`]).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ParameterAccess {
    /// The six parameter services are served; sets of live parameters are applied.
    #[default]
    ReadWrite,
    /// The services are served, every set is refused (a robot on a shared network).
    ReadOnly,
    /// No parameter services and no `/parameter_events` from helicoid's parameters.
    Off,
}

/// QoS of the `/foot_forces` topic. Durability is always volatile.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(deny_unknown_fields, default)]
pub struct QosConfig {
    /// `reliable` (default; never blocking, see [`Reliability`]) or `best_effort`.
    pub reliability: Reliability,
    /// History depth (keep last), samples, 1..=1000. Default 1: only the newest answer matters.
    pub depth: u16,
}

impl Default for QosConfig {
    fn default() -> Self {
        QosConfig {
            reliability: Reliability::Reliable,
            depth: 1,
        }
    }
}

impl QosConfig {
    /// The ros2-client profile: volatile, keep last `depth`, best effort or reliable with
    /// `WhenFull::Fail` (publish never blocks).
    pub fn profile(&self) -> QosProfile {
        let p = QosProfile::subscription_default().history(History::KeepLast {
            depth: usize::from(self.depth.max(1)),
        });
        match self.reliability {
            Reliability::BestEffort => p.reliability_best_effort(),
            Reliability::Reliable => p.reliability_reliable(WhenFull::Fail),
        }
    }
}

/// The ROS 2 output of the node (`ros:` in the YAML configuration): one non-real-time
/// thread publishing the newest answer of the real-time loop on `foot_forces_topic`, loop
/// statistics on `diagnostics_topic`, RViz markers on `markers_topic` and log lines on
/// `/rosout`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RosConfig {
    /// ROS node name (letters, digits, `_`; not starting with a digit). Default `helicoid`.
    pub node_name: String,
    /// Node namespace, absolute (`/` or `/robot1`, no trailing slash). Default `/`.
    pub namespace: String,
    /// DDS domain id, 0..=232. Unset (default): the environment's `ROS_DOMAIN_ID`, else 0.
    pub domain_id: Option<u16>,
    /// TF frame of every published vector and marker: the body frame of the input. Default
    /// `base_link`; no leading `/`, no whitespace.
    pub frame_id: String,
    /// Keep DDS traffic on the loopback interface (127.0.0.1). Default false; also on when
    /// the environment has `ROS_LOCALHOST_ONLY=1` or `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`.
    pub localhost_only: bool,
    /// Topic of the per-tick `helicoid_msgs/msg/FootForces`. Default `foot_forces`: relative,
    /// so the node's namespace moves it (`/hex1/foot_forces`). A name is absolute (`/x`),
    /// relative to the namespace (`x`) or private to the node (`~/x`: `/<ns>/<node>/x`), as
    /// every ROS 2 name; [`remappings`](Self::remappings) apply to it.
    pub foot_forces_topic: String,
    /// Topic of `diagnostic_msgs/msg/DiagnosticArray`. Default `/diagnostics` (absolute, as
    /// ROS's diagnostics convention has it).
    pub diagnostics_topic: String,
    /// Topic of `visualization_msgs/msg/MarkerArray`. Default `~/markers` (`/helicoid/markers`
    /// for the node `/helicoid`).
    pub markers_topic: String,
    /// Remap rules for the node's topic and service names, `from:=to` as `--ros-args -r`
    /// writes them (`foot_forces:=/hex1/forces`, `rostopic://...`, `rosservice://...`), first
    /// match wins. `-r` rules on the command line come before these. Default none.
    pub remappings: Vec<String>,
    /// Publish the node's log lines on `/rosout` (`--ros-args --disable-rosout-logs` turns it
    /// off). Default true.
    pub rosout: bool,
    /// QoS of `foot_forces_topic`. Default reliable, keep last 1, volatile: every
    /// subscriber matches, the default-QoS ones and the sensor-data (best-effort) ones.
    pub foot_forces_qos: QosConfig,
    /// Highest rate of `foot_forces_topic`, Hz, in (0, 1000]. Unset (default): every new
    /// answer of the loop is published (the loop rate, at most about 1 kHz); set: the
    /// newest answer is published at most this often (decimation).
    pub publish_rate_hz: Option<f64>,
    /// Rate of `diagnostics_topic`, Hz, in (0, 100]. Default 1.
    pub diagnostics_rate_hz: f64,
    /// Rate of `markers_topic`, Hz, in (0, 100]. Default 10.
    pub markers_rate_hz: f64,
    /// Length of a force arrow per newton, m/N, in (0, 1]. Default 0.01 (1 m per 100 N).
    pub marker_force_scale_m_per_n: f64,
    /// Smallest height of a friction-cone marker along the normal, m, in (0, 10]. Default
    /// 0.1. The drawn cone is at least as high as the force arrow's normal component, so an
    /// arrow inside the drawn cone is a force inside the friction cone.
    pub marker_cone_height_m: f64,
    /// Length of the drawn screw axis segment, centred on the axis point, m, in (0, 100].
    /// Default 1.
    pub marker_axis_length_m: f64,
    /// ROS 2 parameters: `read_write` (default), `read_only` (every set refused) or `off`
    /// (no parameter services).
    pub parameters: ParameterAccess,
    /// Simulated time (the ROS parameter `use_sim_time`, restart-only). Default false: the
    /// system clock. True: the node follows `/clock` (`rosgraph_msgs/msg/Clock`) as rclcpp's
    /// time source does: it stamps its outputs with that ROS time and measures the input
    /// timeout, the hold, the ramp and its deadline ticks in it (docs/ros.md, "Simulated time").
    pub use_sim_time: bool,
    /// Serve `~/get_type_description` (REP 2011), as rclpy and rclcpp do unless their
    /// read-only parameter `start_type_description_service` is false (helicoid's parameter of
    /// that name is this field). Default true.
    pub start_type_description_service: bool,
    /// A managed (lifecycle) node: start `unconfigured` and follow `~/change_state`
    /// (`configure`, `activate`, `deactivate`, `cleanup`, `shutdown`), answering only while
    /// `active` ([`super::lifecycle`]). Default false: active from the start, no lifecycle
    /// services.
    pub lifecycle: bool,
}

impl Default for RosConfig {
    fn default() -> Self {
        RosConfig {
            node_name: "helicoid".into(),
            namespace: "/".into(),
            domain_id: None,
            frame_id: "base_link".into(),
            localhost_only: false,
            foot_forces_topic: "foot_forces".into(),
            diagnostics_topic: "/diagnostics".into(),
            markers_topic: "~/markers".into(),
            remappings: Vec::new(),
            rosout: true,
            foot_forces_qos: QosConfig::default(),
            publish_rate_hz: None,
            diagnostics_rate_hz: 1.0,
            markers_rate_hz: 10.0,
            marker_force_scale_m_per_n: 0.01,
            marker_cone_height_m: 0.1,
            marker_axis_length_m: 1.0,
            parameters: ParameterAccess::ReadWrite,
            use_sim_time: false,
            start_type_description_service: true,
            lifecycle: false,
        }
    }
}

/// Reads an environment variable; unset or not UTF-8 is `None`.
fn env_var(name: &str) -> Option<String> {
    std::env::var(name).ok()
}

impl RosConfig {
    /// Checks every field (and `ROS_DOMAIN_ID` when `domain_id` is unset). The error names
    /// the first bad key as `ros.<key>`.
    pub fn validate(&self) -> Result<(), RosConfigError> {
        self.validate_with_env(&env_var)
    }

    /// [`validate`](Self::validate) with the environment given as a lookup function.
    pub fn validate_with_env(&self, env: &dyn Fn(&str) -> Option<String>) -> Result<(), RosConfigError> {
        // The ranges, from the configuration table (the same check as the whole
        // configuration's, here for the `ros:` section alone).
        let tree = serde_norway::to_value(self).unwrap_or(serde_norway::Value::Null);
        let mut root = serde_norway::Mapping::new();
        root.insert("ros".into(), tree);
        schema::check_ranges(&serde_norway::Value::Mapping(root)).map_err(|e| RosConfigError {
            key: e.key.strip_prefix("ros.").unwrap_or(e.key),
            reason: e.reason(),
        })?;
        self.validate_names_with_env(env)
    }

    /// [`validate`](Self::validate) without the ranges (which
    /// [`crate::config::NodeConfig::validate`] checks for the whole configuration).
    pub(crate) fn validate_names(&self) -> Result<(), RosConfigError> {
        self.validate_names_with_env(&env_var)
    }

    fn validate_names_with_env(&self, env: &dyn Fn(&str) -> Option<String>) -> Result<(), RosConfigError> {
        if let Err(e) = NodeName::new("/", &self.node_name) {
            return Err(RosConfigError::new(
                "node_name",
                format!("{:?} is not a valid ROS node name ({e})", self.node_name),
            ));
        }
        if !self.namespace.starts_with('/') {
            return Err(RosConfigError::new(
                "namespace",
                format!("{:?} must be absolute (start with '/')", self.namespace),
            ));
        }
        if self.namespace != "/" {
            if let Err(reason) = check_absolute_name(&self.namespace) {
                return Err(RosConfigError::new(
                    "namespace",
                    format!("{:?} is not a valid namespace: {reason}", self.namespace),
                ));
            }
        }
        if let Err(e) = NodeName::new(&self.namespace, &self.node_name) {
            return Err(RosConfigError::new(
                "namespace",
                format!("{:?} is not a valid namespace ({e})", self.namespace),
            ));
        }
        if self.domain_id.is_none() {
            domain_id_from_env(env)?;
        }
        if self.frame_id.is_empty() {
            return Err(RosConfigError::new("frame_id", "must not be empty"));
        }
        if self.frame_id.starts_with('/') || self.frame_id.chars().any(char::is_whitespace) {
            return Err(RosConfigError::new(
                "frame_id",
                format!(
                    "{:?}: a TF frame id has no leading '/' and no whitespace",
                    self.frame_id
                ),
            ));
        }
        self.remap_rules()?;
        let mut topics = Vec::with_capacity(3);
        for (key, topic) in [
            ("foot_forces_topic", &self.foot_forces_topic),
            ("diagnostics_topic", &self.diagnostics_topic),
            ("markers_topic", &self.markers_topic),
        ] {
            if let Some(c) = topic
                .chars()
                .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~')))
            {
                return Err(RosConfigError::new(
                    key,
                    format!("{topic:?} is not a valid topic name: character {c:?} is not allowed"),
                ));
            }
            if topic.is_empty() || (topic.contains('~') && !(topic == "~" || topic.starts_with("~/"))) {
                return Err(RosConfigError::new(
                    key,
                    format!("{topic:?} is not a valid topic name: '~' only starts a private name (~/x)"),
                ));
            }
            let resolved = self
                .resolve_topic(topic)
                .map_err(|reason| RosConfigError::new(key, format!("{topic:?} is not a valid topic name: {reason}")))?;
            topics.push(resolved);
        }
        if topics[0] == topics[1] || topics[0] == topics[2] {
            return Err(RosConfigError::new(
                "foot_forces_topic",
                format!("{:?} ({}) is used by another output", self.foot_forces_topic, topics[0]),
            ));
        }
        if topics[1] == topics[2] {
            return Err(RosConfigError::new(
                "markers_topic",
                format!("{:?} ({}) is used by another output", self.markers_topic, topics[2]),
            ));
        }
        Ok(())
    }

    /// The node's fully qualified name: `/<namespace>/<node_name>`.
    pub fn fully_qualified_name(&self) -> String {
        format!("{}/{}", self.namespace.trim_end_matches('/'), self.node_name)
    }

    /// The parsed [`remappings`](Self::remappings); a rule that does not parse, or that
    /// renames the node (use `node_name` and `namespace`), is refused.
    pub fn remap_rules(&self) -> Result<Vec<RemapRule>, RosConfigError> {
        self.remappings
            .iter()
            .map(|r| match RemapRule::parse(r) {
                Ok(
                    rule @ RemapRule {
                        remap: Remap::Name { .. },
                        ..
                    },
                ) => Ok(rule),
                Ok(_) => Err(RosConfigError::new(
                    "remappings",
                    format!("{r:?}: set the node's name and namespace with ros.node_name and ros.namespace"),
                )),
                Err(e) => Err(RosConfigError::new("remappings", e.to_string())),
            })
            .collect()
    }

    /// The absolute name a topic name of the node resolves to: expanded against the node's
    /// namespace and name, then remapped (as rcl resolves a publisher's topic).
    pub fn resolve_topic(&self, name: &str) -> Result<String, String> {
        self.resolve(name, NameKind::Topic)
    }

    /// [`resolve_topic`](Self::resolve_topic) for a service name (`~/get_parameters`).
    pub fn resolve_service(&self, name: &str) -> Result<String, String> {
        self.resolve(name, NameKind::Service)
    }

    fn resolve(&self, name: &str, kind: NameKind) -> Result<String, String> {
        let rules = self.remap_rules().map_err(|e| e.to_string())?;
        let expanded = expand_name(name, &self.node_name, &self.namespace);
        let resolved = remap_name(&expanded, kind, &rules, &self.node_name, &self.namespace);
        check_absolute_name(&resolved)?;
        Ok(resolved)
    }

    /// The DDS domain: `domain_id`, else `ROS_DOMAIN_ID`, else 0 (also 0 when the variable
    /// is invalid, which [`validate`](Self::validate) reports).
    pub fn effective_domain_id(&self) -> u16 {
        self.effective_domain_id_with_env(&env_var)
    }

    /// [`effective_domain_id`](Self::effective_domain_id) with the environment given as a
    /// lookup function.
    pub fn effective_domain_id_with_env(&self, env: &dyn Fn(&str) -> Option<String>) -> u16 {
        match self.domain_id {
            Some(d) => d,
            None => domain_id_from_env(env).ok().flatten().unwrap_or(0),
        }
    }

    /// Whether to keep DDS on loopback: `localhost_only`, or `ROS_LOCALHOST_ONLY=1`, or
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` in the environment.
    pub fn effective_localhost_only(&self) -> bool {
        self.effective_localhost_only_with_env(&env_var)
    }

    /// [`effective_localhost_only`](Self::effective_localhost_only) with the environment
    /// given as a lookup function.
    pub fn effective_localhost_only_with_env(&self, env: &dyn Fn(&str) -> Option<String>) -> bool {
        self.localhost_only
            || env("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1")
            || env("ROS_AUTOMATIC_DISCOVERY_RANGE").is_some_and(|v| v.trim().eq_ignore_ascii_case("LOCALHOST"))
    }
}

/// `ROS_DOMAIN_ID`: unset or empty is `None` (ROS's default 0), else a number 0..=232.
fn domain_id_from_env(env: &dyn Fn(&str) -> Option<String>) -> Result<Option<u16>, RosConfigError> {
    let Some(v) = env("ROS_DOMAIN_ID") else {
        return Ok(None);
    };
    let t = v.trim();
    if t.is_empty() {
        return Ok(None);
    }
    match t.parse::<u16>() {
        Ok(d) if d <= MAX_DOMAIN_ID => Ok(Some(d)),
        _ => Err(RosConfigError::new(
            "domain_id",
            format!(
                "unset, and the environment's ROS_DOMAIN_ID={v:?} is not a domain id in \
                 0..={MAX_DOMAIN_ID}"
            ),
        )),
    }
}

/// Checks an absolute ROS 2 topic or namespace name: starts with `/`, tokens of letters,
/// digits and `_` separated by single `/`, no token starting with a digit, no `__`, no
/// trailing `/`, no `~` or `{}` substitutions. Returns ros2-client's parsed [`Name`].
pub fn check_absolute_name(name: &str) -> Result<Name, String> {
    if !name.starts_with('/') {
        return Err("must be absolute (start with '/')".into());
    }
    if name.len() > 255 {
        return Err("longer than 255 characters".into());
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '/'))
    {
        return Err(format!("character {c:?} is not allowed"));
    }
    if name.ends_with('/') {
        return Err("must not end with '/'".into());
    }
    if name.contains("//") {
        return Err("must not contain '//'".into());
    }
    if name.contains("__") {
        return Err("must not contain '__'".into());
    }
    if let Some(tok) = name[1..]
        .split('/')
        .find(|t| t.starts_with(|c: char| c.is_ascii_digit()))
    {
        return Err(format!("token {tok:?} starts with a digit"));
    }
    let parsed = Name::parse(name).map_err(|e| e.to_string())?;
    if !parsed.is_absolute() {
        return Err("must be absolute (start with '/')".into());
    }
    Ok(parsed)
}
