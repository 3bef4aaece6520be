//! Offline scenarios for `helicoid solve`: a wrench and a contact set in YAML or JSON.
//!
//! ```
//! let yaml = "wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n";
//! let s = helicoid_node::scenario::Scenario::from_yaml(yaml).unwrap();
//! let (set, w) = s.build::<8>().unwrap();
//! assert_eq!(set.len(), 3);
//! assert_eq!(w.force.z, 30.0);
//! ```

use crate::config::ContactDefaults;
use helicoid::{ContactSet, InputError, Name, Site, Wrench};
use helicoid_qp::AllocatorConfig;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a scenario could not be used. `Display` is one line naming the field.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// YAML syntax or schema error (unknown field, wrong type, missing field).
    #[error("{0}")]
    Yaml(#[from] serde_norway::Error),
    /// JSON syntax or schema error.
    #[error("{0}")]
    Json(#[from] serde_json::Error),
    /// A value the core rejects; names the contact and the field.
    #[error("{where_}{source}")]
    Invalid {
        /// `"contacts[i] (name): "` or `""`.
        where_: String,
        /// The error.
        source: InputError,
    },
    /// Allocator settings out of range.
    #[error(transparent)]
    Allocator(#[from] helicoid_qp::ConfigError),
    /// Too many contacts for the capacity.
    #[error("contacts: {count} contacts exceed the capacity of {capacity}")]
    TooMany {
        /// Number given.
        count: usize,
        /// The capacity.
        capacity: usize,
    },
}

/// The demanded body wrench, body frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WrenchSpec {
    /// Net force Q, N.
    pub force: [f64; 3],
    /// Net moment T about the frame origin, N·m. Default zero.
    #[serde(default)]
    pub torque: [f64; 3],
}

/// One contact of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Foot name (up to 23 bytes).
    pub name: String,
    /// Position, m, body frame.
    pub position: [f64; 3],
    /// Outward surface normal, any non-zero length (normalised on load). Default +z.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Stance flag. Default true.
    #[serde(default)]
    pub in_contact: Option<bool>,
    /// Overrides `defaults.mu`.
    #[serde(default)]
    pub mu: Option<f64>,
    /// Overrides `defaults.friction_safety`.
    #[serde(default)]
    pub friction_safety: Option<f64>,
    /// Overrides `defaults.normal_min`, N.
    #[serde(default)]
    pub normal_min: Option<f64>,
    /// Overrides `defaults.normal_max`, N.
    #[serde(default)]
    pub normal_max: Option<f64>,
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// What the contact forces must exert on the body.
    pub wrench: WrenchSpec,
    /// Defaults for every contact (the node's: μ 0.6, safety 0.9, 2 to 150 N).
    #[serde(default)]
    pub defaults: ContactDefaults,
    /// The contacts, in output order.
    pub contacts: Vec<ContactSpec>,
    /// Optional allocator settings, used as given. Without them: the node's defaults
    /// with an offline time budget of [`OFFLINE_TIME_BUDGET_US`], so that a loaded
    /// machine does not turn an offline answer into a timeout.
    #[serde(default)]
    pub allocator: Option<AllocatorConfig>,
}

/// Time budget of `helicoid solve` when the scenario sets no allocator settings, µs.
pub const OFFLINE_TIME_BUDGET_US: f64 = 100_000.0;

impl Scenario {
    /// The allocator settings this scenario runs with.
    pub fn allocator_config(&self) -> AllocatorConfig {
        self.allocator.unwrap_or(AllocatorConfig {
            time_budget_us: OFFLINE_TIME_BUDGET_US,
            ..AllocatorConfig::default()
        })
    }

    /// Parses YAML (JSON is accepted too, being YAML).
    pub fn from_yaml(text: &str) -> Result<Scenario, ScenarioError> {
        Ok(serde_norway::from_str(text)?)
    }

    /// Reads a file: `.json` as JSON, anything else as YAML.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.display().to_string(),
            source,
        })?;
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            Ok(serde_json::from_str(&text)?)
        } else {
            Scenario::from_yaml(&text)
        }
    }

    /// The validated contact set and wrench.
    pub fn build<const N: usize>(&self) -> Result<(ContactSet<N>, Wrench), ScenarioError> {
        self.allocator_config().validate()?;
        if self.contacts.len() > N {
            return Err(ScenarioError::TooMany {
                count: self.contacts.len(),
                capacity: N,
            });
        }
        let mut set = ContactSet::new();
        let d = &self.defaults;
        for (i, c) in self.contacts.iter().enumerate() {
            let where_ = format!("contacts[{i}] ({}): ", c.name);
            let invalid = |source| ScenarioError::Invalid {
                where_: where_.clone(),
                source,
            };
            let name = Name::new(&c.name).ok_or(invalid(InputError::NameTooLong { site: Site::Contact(i) }))?;
            let overrides = [c.mu, c.friction_safety, c.normal_min, c.normal_max];
            let normal = Vector3::from(c.normal.unwrap_or([0.0, 0.0, 1.0]));
            let contact = d
                .contact(
                    i,
                    name,
                    Vector3::from(c.position),
                    normal,
                    c.in_contact.unwrap_or(true),
                    overrides,
                )
                .map_err(invalid)?;
            set.push(contact).map_err(invalid)?;
        }
        let w = Wrench::new(Vector3::from(self.wrench.force), Vector3::from(self.wrench.torque));
        w.validate().map_err(|source| ScenarioError::Invalid {
            where_: String::new(),
            source,
        })?;
        Ok((set, w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "wrench: {force: [0, 0, 30]}\ndefaults: {mu: 0.6}\ncontacts:\n  - {name: a, position: [0.3, 0, 0], mu: 0.4}\n  - {name: b, position: [-0.3, 0.2, 0], in_contact: false}\n";

    #[test]
    fn defaults_and_overrides() {
        let (set, _) = Scenario::from_yaml(OK).unwrap().build::<8>().unwrap();
        assert_eq!(set.get(0).unwrap().mu, 0.4);
        assert_eq!(set.get(1).unwrap().mu, 0.6);
        assert!(!set.get(1).unwrap().in_contact);
    }

    #[test]
    fn errors_name_the_field() {
        let e = Scenario::from_yaml(&OK.replace("mu: 0.4", "mu: -0.4"))
            .unwrap()
            .build::<8>()
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("contacts[0] (a): contact 0: mu = -0.4 must be greater than 0"),
            "{e}"
        );
        let e = Scenario::from_yaml(&OK.replace("mu: 0.4", "mu: .nan"))
            .unwrap()
            .build::<8>()
            .unwrap_err();
        assert!(e.to_string().contains("mu is not finite"), "{e}");
        let e = Scenario::from_yaml(&OK.replace("mu: 0.4", "muu: 0.4")).unwrap_err();
        assert!(e.to_string().contains("unknown field `muu`"), "{e}");
        let e = Scenario::from_yaml(OK).unwrap().build::<1>().unwrap_err();
        assert_eq!(e.to_string(), "contacts: 2 contacts exceed the capacity of 1");
        let e = Scenario::from_yaml(&OK.replace("mu: 0.4", "normal_min: 9, normal_max: 3"))
            .unwrap()
            .build::<8>()
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("normal_min = 9 N is greater than normal_max = 3 N"),
            "{e}"
        );
    }
}
