//! Offline scenarios for `helicoid solve`: a wrench and a contact set in YAML or JSON.
//!
//! ```
//! let yaml = "wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n";
//! let s = helicoid_solve::scenario::Scenario::from_yaml(yaml).unwrap();
//! let (set, w) = s.build::<8>().unwrap();
//! assert_eq!(set.len(), 3);
//! assert_eq!(w.force.z, 30.0);
//!
//! // A contact may carry its leg: the Jacobian (rows) and per-joint torque limits.
//! let yaml = yaml.replace("{name: a, position: [0.3, 0, 0]}",
//!     "{name: a, position: [0.3, 0, 0], leg: {jacobian: [[0, 0.1, 0], [0.2, 0, 0], [0, 0.1, 0.15]], torque_max: [5, 5, 5]}}");
//! let (set, _) = helicoid_solve::scenario::Scenario::from_yaml(&yaml).unwrap().build::<8>().unwrap();
//! let leg = set.get(0).unwrap().leg.unwrap();
//! assert_eq!((leg.jacobian[(1, 0)], leg.torque_max.x), (0.2, 5.0));
//! ```

use helicoid::{ContactSet, InputError, Leg, Name, Site, Wrench};
use helicoid_config::ContactDefaults;
use helicoid_qp::AllocatorConfig;
use nalgebra::{Matrix3, Vector3};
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
    /// A value of `defaults` the core rejects, whichever contact would use it.
    #[error("defaults: {}", .source.without_site())]
    Defaults {
        /// The error (its site is contact 0).
        source: InputError,
    },
    /// Two contacts with one name (contacts are matched by name).
    #[error("contacts[{index}].name: duplicate name {name:?}")]
    DuplicateName {
        /// Index of the second contact with the name.
        index: usize,
        /// The name.
        name: String,
    },
    /// Allocator settings out of range.
    #[error(transparent)]
    Allocator(#[from] helicoid_qp::ConfigError),
    /// The allocator could not be set up (its solver refused the program).
    #[error("allocator setup: {0}")]
    Setup(#[source] helicoid_qp::SetupError),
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
    /// The leg behind the foot: the allocation then keeps its joint torques within
    /// their limits. Default none (no torque limit).
    #[serde(default)]
    pub leg: Option<LegSpec>,
}

/// A contact's leg: its Jacobian and its joints' torque limits. The joint torques that
/// hold a ground reaction F are τ = −Jᵀ F; the allocation keeps |τ_k| ≤ τ_max,k.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegSpec {
    /// J in the body frame, as its three rows (foot velocity x, y, z = J q̇; one column
    /// per joint), m; each |entry| ≤ 100 ([`helicoid::JACOBIAN_LIMIT`]).
    pub jacobian: [[f64; 3]; 3],
    /// Torque limit of each joint τ_max,k, N·m, in (0, 1e6]
    /// ([`helicoid::JOINT_TORQUE_LIMIT`]).
    pub torque_max: [f64; 3],
}

impl LegSpec {
    /// The core's leg (unchecked: the contact set validates it).
    pub fn leg(&self) -> Leg {
        let j = &self.jacobian;
        Leg::new(
            Matrix3::new(
                j[0][0], j[0][1], j[0][2], j[1][0], j[1][1], j[1][2], j[2][0], j[2][1], j[2][2],
            ),
            Vector3::from(self.torque_max),
        )
    }
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// What the contact forces must exert on the body (`force` required, `torque`
    /// default zero).
    pub wrench: WrenchSpec,
    /// Defaults for every contact (the node's: μ 0.6, safety 0.9, 2 to 150 N).
    #[serde(default)]
    pub defaults: ContactDefaults,
    /// The contacts, in output order, with distinct names.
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
        let d = &self.defaults;
        d.validate().map_err(|source| ScenarioError::Defaults { source })?;
        if let Some(index) = helicoid_config::first_duplicate_name(self.contacts.iter().map(|c| c.name.as_str())) {
            return Err(ScenarioError::DuplicateName {
                index,
                name: self.contacts[index].name.clone(),
            });
        }
        let mut set = ContactSet::new();
        for (i, c) in self.contacts.iter().enumerate() {
            let where_ = format!("contacts[{i}] ({}): ", c.name);
            let invalid = |source| ScenarioError::Invalid {
                where_: where_.clone(),
                source,
            };
            let name = Name::new(&c.name).ok_or(invalid(InputError::NameTooLong { site: Site::Contact(i) }))?;
            let overrides = [c.mu, c.friction_safety, c.normal_min, c.normal_max];
            let normal = Vector3::from(c.normal.unwrap_or([0.0, 0.0, 1.0]));
            let mut contact = d
                .contact(
                    i,
                    name,
                    Vector3::from(c.position),
                    normal,
                    c.in_contact.unwrap_or(true),
                    overrides,
                )
                .map_err(invalid)?;
            // Checked with the rest of the contact by `push`.
            contact.leg = c.leg.as_ref().map(LegSpec::leg);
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

    const LEG: &str = "leg: {jacobian: [[0, -0.1, 0.05], [0.2, 0, 0], [0, 0.15, 0.1]], torque_max: [4, 5, 6]}";

    #[test]
    fn legs_are_read_by_rows() {
        let (set, _) = Scenario::from_yaml(&OK.replace("mu: 0.4", LEG))
            .unwrap()
            .build::<8>()
            .unwrap();
        let leg = set.get(0).unwrap().leg.expect("a leg");
        assert_eq!(
            leg.jacobian.row(0).iter().copied().collect::<Vec<_>>(),
            [0.0, -0.1, 0.05]
        );
        assert_eq!(
            leg.jacobian.column(0).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.2, 0.0]
        );
        assert_eq!(leg.torque_max, Vector3::new(4.0, 5.0, 6.0));
        assert_eq!(set.get(1).unwrap().leg, None, "no leg: no torque limit");
        // JSON too, and the per-contact normal-force range beside it.
        let json = r#"{"wrench": {"force": [0, 0, 30]}, "contacts": [{"name": "a", "position": [0.3, 0, 0], "normal_min": 0, "normal_max": 20, "leg": {"jacobian": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "torque_max": [1, 2, 3]}}]}"#;
        let s: Scenario = serde_json::from_str(json).unwrap();
        let (set, _) = s.build::<8>().unwrap();
        let c = set.get(0).unwrap();
        assert_eq!((c.normal_min, c.normal_max), (0.0, 20.0));
        assert_eq!(c.leg.unwrap().jacobian, Matrix3::identity());
    }

    #[test]
    fn bad_legs_name_the_contact_and_the_field() {
        let text = |leg: &str| OK.replace("mu: 0.4", leg);
        let build = |leg: &str| {
            Scenario::from_yaml(&text(leg))
                .unwrap()
                .build::<8>()
                .unwrap_err()
                .to_string()
        };
        let e = build(&LEG.replace("0.2", "200"));
        assert_eq!(
            e,
            "contacts[0] (a): contact 0: jacobian = 200.0 is outside [-100.0, 100.0]"
        );
        let e = build(&LEG.replace("0.2", ".nan"));
        assert_eq!(e, "contacts[0] (a): contact 0: jacobian is not finite");
        let e = build(&LEG.replace("[4, 5, 6]", "[4, 0, 6]"));
        assert!(e.starts_with("contacts[0] (a): contact 0: torque_max = 0.0"), "{e}");
        let e = build(&LEG.replace("[4, 5, 6]", "[4, -5, 6]"));
        assert!(e.starts_with("contacts[0] (a): contact 0: torque_max = -5.0"), "{e}");
        let e = build(&LEG.replace("[4, 5, 6]", "[4, 5, 2e6]"));
        assert!(
            e.starts_with("contacts[0] (a): contact 0: torque_max = 2000000.0"),
            "{e}"
        );
        // Schema errors: a short row, a missing field, an unknown field.
        let e = Scenario::from_yaml(&text(&LEG.replace("[0.2, 0, 0]", "[0.2, 0]")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("contacts[0].leg.jacobian[1]") && e.contains("length 2"),
            "{e}"
        );
        let e = Scenario::from_yaml(&text("leg: {jacobian: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing field `torque_max`"), "{e}");
        let e = Scenario::from_yaml(&text(&LEG.replace("torque_max", "torque_maxx")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `torque_maxx`"), "{e}");
    }
}
