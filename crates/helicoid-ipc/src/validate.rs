//! Validation of a received [`ContactState`].
//!
//! [`ContactState::validate`] is real-time safe: no allocation, no system call, no panic, a fixed
//! bound of work (at most [`MAX_CONTACTS`] entries). Its error is a small `Copy` value that names
//! the first problem found, so the node can report it without formatting on the hot path.

use core::fmt;

use crate::payload::{ContactState, CONTACT_STATE_VERSION, MAX_CONTACTS};

/// A contact normal whose Euclidean norm is below this is rejected as zero (for contacts in
/// stance).
pub const MIN_NORMAL_NORM: f64 = 1e-6;

/// The field of a payload an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PayloadField {
    /// `ContactState::wrench_force`
    WrenchForce,
    /// `ContactState::wrench_torque`
    WrenchTorque,
    /// `ContactSample::position`
    Position,
    /// `ContactSample::normal`
    Normal,
    /// `ContactSample::mu`
    Mu,
    /// `ContactSample::in_contact`
    InContact,
    /// `ContactSample::has_mu`
    HasMu,
}

impl PayloadField {
    /// The field's name in the payload definition.
    pub const fn name(self) -> &'static str {
        match self {
            PayloadField::WrenchForce => "wrench_force",
            PayloadField::WrenchTorque => "wrench_torque",
            PayloadField::Position => "position",
            PayloadField::Normal => "normal",
            PayloadField::Mu => "mu",
            PayloadField::InContact => "in_contact",
            PayloadField::HasMu => "has_mu",
        }
    }
}

impl fmt::Display for PayloadField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a [`ContactState`] was rejected. The first problem found is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PayloadError {
    /// `version` is not [`CONTACT_STATE_VERSION`].
    UnknownVersion(u32),
    /// `contact_count` is larger than [`MAX_CONTACTS`].
    TooManyContacts(u32),
    /// A NaN or infinity in `field`; `contact` is the index for per-contact fields and `None`
    /// for the wrench.
    NonFinite {
        /// The offending field.
        field: PayloadField,
        /// Contact index, `None` for the wrench.
        contact: Option<u8>,
    },
    /// A contact in stance has a normal with norm below [`MIN_NORMAL_NORM`].
    ZeroNormal {
        /// Contact index.
        contact: u8,
    },
    /// `in_contact` or `has_mu` is neither 0 nor 1 (usually a layout mismatch).
    InvalidFlag {
        /// [`PayloadField::InContact`] or [`PayloadField::HasMu`].
        field: PayloadField,
        /// Contact index.
        contact: u8,
        /// The value found.
        value: u8,
    },
    /// A friction override (`has_mu = 1`) with `mu < 0`.
    NegativeMu {
        /// Contact index.
        contact: u8,
    },
}

impl fmt::Display for PayloadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PayloadError::UnknownVersion(v) => {
                write!(f, "unknown ContactState version {v} (expected {CONTACT_STATE_VERSION})")
            }
            PayloadError::TooManyContacts(n) => {
                write!(f, "contact_count {n} exceeds MAX_CONTACTS = {MAX_CONTACTS}")
            }
            PayloadError::NonFinite { field, contact: None } => {
                write!(f, "non-finite value in {field}")
            }
            PayloadError::NonFinite {
                field,
                contact: Some(i),
            } => {
                write!(f, "non-finite value in contacts[{i}].{field}")
            }
            PayloadError::ZeroNormal { contact } => {
                write!(f, "contacts[{contact}].normal is (near) zero for a contact in stance")
            }
            PayloadError::InvalidFlag { field, contact, value } => {
                write!(f, "contacts[{contact}].{field} = {value}, expected 0 or 1")
            }
            PayloadError::NegativeMu { contact } => {
                write!(f, "contacts[{contact}].mu is negative")
            }
        }
    }
}

impl core::error::Error for PayloadError {}

#[inline]
fn all_finite(v: &[f64; 3]) -> bool {
    v[0].is_finite() && v[1].is_finite() && v[2].is_finite()
}

impl ContactState {
    /// Checks the sample before it is used. Real-time safe (no allocation, bounded work).
    ///
    /// Checked, in this order, reporting the first failure:
    /// 1. `version == CONTACT_STATE_VERSION`;
    /// 2. `contact_count <= MAX_CONTACTS`;
    /// 3. `wrench_force`, `wrench_torque` finite;
    /// 4. for each of the first `contact_count` contacts: `in_contact` and `has_mu` are 0 or 1;
    ///    `position` and `normal` finite; the normal of a contact *in stance* has a norm of at
    ///    least [`MIN_NORMAL_NORM`] (a swing foot may send a zero normal); if `has_mu == 1`,
    ///    `mu` is finite and not negative.
    ///
    /// Entries past `contact_count` are not looked at. A state with no foot in stance is valid
    /// (flight phase); what to do with it is the allocator's decision.
    pub fn validate(&self) -> Result<(), PayloadError> {
        if self.version != CONTACT_STATE_VERSION {
            return Err(PayloadError::UnknownVersion(self.version));
        }
        if self.contact_count as usize > MAX_CONTACTS {
            return Err(PayloadError::TooManyContacts(self.contact_count));
        }
        if !all_finite(&self.wrench_force) {
            return Err(PayloadError::NonFinite {
                field: PayloadField::WrenchForce,
                contact: None,
            });
        }
        if !all_finite(&self.wrench_torque) {
            return Err(PayloadError::NonFinite {
                field: PayloadField::WrenchTorque,
                contact: None,
            });
        }
        for (i, c) in self.active_contacts().iter().enumerate() {
            let contact = i as u8;
            if c.in_contact > 1 {
                return Err(PayloadError::InvalidFlag {
                    field: PayloadField::InContact,
                    contact,
                    value: c.in_contact,
                });
            }
            if c.has_mu > 1 {
                return Err(PayloadError::InvalidFlag {
                    field: PayloadField::HasMu,
                    contact,
                    value: c.has_mu,
                });
            }
            if !all_finite(&c.position) {
                return Err(PayloadError::NonFinite {
                    field: PayloadField::Position,
                    contact: Some(contact),
                });
            }
            if !all_finite(&c.normal) {
                return Err(PayloadError::NonFinite {
                    field: PayloadField::Normal,
                    contact: Some(contact),
                });
            }
            if c.in_contact == 1 {
                let n2 = c.normal[0] * c.normal[0] + c.normal[1] * c.normal[1] + c.normal[2] * c.normal[2];
                // The components are finite here, so n2 is never NaN (an overflow to +inf is
                // not zero and passes).
                if n2 < MIN_NORMAL_NORM * MIN_NORMAL_NORM {
                    return Err(PayloadError::ZeroNormal { contact });
                }
            }
            if c.has_mu == 1 {
                if !c.mu.is_finite() {
                    return Err(PayloadError::NonFinite {
                        field: PayloadField::Mu,
                        contact: Some(contact),
                    });
                }
                if c.mu < 0.0 {
                    return Err(PayloadError::NegativeMu { contact });
                }
            }
        }
        Ok(())
    }
}
