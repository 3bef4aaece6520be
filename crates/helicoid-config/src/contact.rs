//! Friction and limits shared by the contacts of the node and of a `helicoid solve` scenario.

use helicoid::{Contact, Name};
use serde::{Deserialize, Serialize};

/// Friction and limits shared by every contact unless the contact overrides them
/// (`legs.defaults` of the node, `defaults` of a `helicoid solve` scenario).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactDefaults {
    /// Friction coefficient μ, in [0.001, 10]. Live.
    pub mu: f64,
    /// Friction safety factor s, in [0.01, 1]. Live.
    pub friction_safety: f64,
    /// Lowest normal force in stance, N, in [0, normal_max]. Live.
    pub normal_min: f64,
    /// Highest normal force in stance, N, in [normal_min, 1e8]. Live.
    pub normal_max: f64,
}

impl Default for ContactDefaults {
    fn default() -> Self {
        ContactDefaults {
            mu: 0.6,
            friction_safety: 0.9,
            normal_min: 2.0,
            normal_max: 150.0,
        }
    }
}

/// Per-contact overrides of [`ContactDefaults`]: μ, safety, normal_min, normal_max.
pub type Overrides = [Option<f64>; 4];

/// The index of the first name equal to an earlier one. Contacts are matched by name (in
/// messages, parameters and the simulator), so the node's legs and a scenario's contacts
/// must be distinct.
pub fn first_duplicate_name<'a>(names: impl IntoIterator<Item = &'a str>) -> Option<usize> {
    let names: Vec<&str> = names.into_iter().collect();
    (0..names.len()).find(|&i| names[..i].contains(&names[i]))
}

impl ContactDefaults {
    /// Checks the defaults on their own (μ, safety factor, finite limits with
    /// normal_min ≤ normal_max), as any contact without overrides would be checked.
    /// The error's site is contact 0; [`helicoid::InputError::without_site`] gives the message alone.
    pub fn validate(&self) -> Result<(), helicoid::InputError> {
        self.contact(
            0,
            Name::default(),
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::z(),
            true,
            [None; 4],
        )
        .map(|_| ())
    }

    /// A contact with these defaults under `overrides`, validated (`index` labels
    /// errors; the normal is normalised).
    pub fn contact(
        &self,
        index: usize,
        name: Name,
        position: nalgebra::Vector3<f64>,
        normal: nalgebra::Vector3<f64>,
        in_contact: bool,
        overrides: Overrides,
    ) -> Result<Contact, helicoid::InputError> {
        let [mu, friction_safety, normal_min, normal_max] = overrides;
        Contact {
            name,
            position,
            normal,
            mu: mu.unwrap_or(self.mu),
            friction_safety: friction_safety.unwrap_or(self.friction_safety),
            normal_min: normal_min.unwrap_or(self.normal_min),
            normal_max: normal_max.unwrap_or(self.normal_max),
            in_contact,
            leg: None,
        }
        .validated(index)
    }
}
