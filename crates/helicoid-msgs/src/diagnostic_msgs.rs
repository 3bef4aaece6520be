//! `diagnostic_msgs`: [`DiagnosticArray`], [`DiagnosticStatus`] and [`KeyValue`].

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `diagnostic_msgs/msg/DiagnosticArray`: the statuses of several components (`/diagnostics`).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct DiagnosticArray {
    /// Time the statuses were collected; frame unused.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

/// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct DiagnosticStatus {
    /// Level of operation: one of [`Self::OK`], [`Self::WARN`], [`Self::ERROR`], [`Self::STALE`]
    /// (`byte` in the `.msg` file).
    pub level: u8,
    /// Name of the component, e.g. `"helicoid: force allocation"`.
    pub name: String,
    /// Human-readable description of the status.
    pub message: String,
    /// Hardware identifier, if any (empty otherwise).
    pub hardware_id: String,
    /// Arbitrary key/value pairs (values as text, units in the key or the value).
    pub values: Vec<KeyValue>,
}
ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

impl DiagnosticStatus {
    /// Level: operating normally.
    pub const OK: u8 = 0;
    /// Level: warning.
    pub const WARN: u8 = 1;
    /// Level: error.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/KeyValue`: one named value of a [`DiagnosticStatus`].
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct KeyValue {
    /// What the value is (e.g. `"solve time p99 (us)"`).
    pub key: String,
    /// The value, as text.
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");

impl KeyValue {
    /// A key/value pair.
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: value.into(),
        }
    }
}
