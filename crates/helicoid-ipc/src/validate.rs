//! Validation of a received [`ContactState`] or [`ContactStateV2`].
//!
//! [`ContactState::validate`] and [`ContactStateV2::validate`] share one implementation (the
//! header, the flags, position, normal and μ of each contact); version 2 adds its flags and,
//! per contact, the normal-force range and the leg. Both are real-time safe: no allocation, no system call, no panic, a fixed
//! bound of work (at most [`MAX_CONTACTS`] entries). Its error is a small `Copy` value that names
//! the first problem found, so the node can report it without formatting on the hot path.

use core::fmt;

use helicoid::{FORCE_LIMIT, JACOBIAN_LIMIT, JOINT_TORQUE_LIMIT};

use crate::payload::{
    ContactSample, ContactSampleV2, ContactState, ContactStateV2, CONTACT_STATE_V2_VERSION, CONTACT_STATE_VERSION,
    MAX_CONTACTS,
};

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
    /// `ContactSampleV2::has_normal_range`
    HasNormalRange,
    /// `ContactSampleV2::has_leg`
    HasLeg,
    /// `ContactSampleV2::normal_min`
    NormalMin,
    /// `ContactSampleV2::normal_max`
    NormalMax,
    /// `ContactSampleV2::jacobian`
    Jacobian,
    /// `ContactSampleV2::torque_max`
    TorqueMax,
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
            PayloadField::HasNormalRange => "has_normal_range",
            PayloadField::HasLeg => "has_leg",
            PayloadField::NormalMin => "normal_min",
            PayloadField::NormalMax => "normal_max",
            PayloadField::Jacobian => "jacobian",
            PayloadField::TorqueMax => "torque_max",
        }
    }
}

impl fmt::Display for PayloadField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a [`ContactState`] or [`ContactStateV2`] was rejected. The first problem found is
/// reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PayloadError {
    /// `version` is not the payload's ([`CONTACT_STATE_VERSION`] for [`ContactState`],
    /// [`CONTACT_STATE_V2_VERSION`] for [`ContactStateV2`]).
    UnknownVersion {
        /// The value found.
        found: u32,
        /// The version of the payload type that was validated.
        expected: u32,
    },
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
    /// `in_contact`, `has_mu`, `has_normal_range` or `has_leg` is neither 0 nor 1 (usually a
    /// layout mismatch).
    InvalidFlag {
        /// [`PayloadField::InContact`], [`PayloadField::HasMu`], [`PayloadField::HasNormalRange`]
        /// or [`PayloadField::HasLeg`].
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
    /// A finite value outside its range (version 2, with its flag set): `normal_min` or
    /// `normal_max` outside [0, [`FORCE_LIMIT`]] N, a `jacobian` entry with |J| >
    /// [`JACOBIAN_LIMIT`] m, a `torque_max` outside (0, [`JOINT_TORQUE_LIMIT`]] N·m.
    OutOfRange {
        /// [`PayloadField::NormalMin`], [`PayloadField::NormalMax`], [`PayloadField::Jacobian`]
        /// or [`PayloadField::TorqueMax`].
        field: PayloadField,
        /// Contact index.
        contact: u8,
    },
    /// `normal_min > normal_max` (version 2, `has_normal_range = 1`).
    InvertedNormalRange {
        /// Contact index.
        contact: u8,
    },
}

impl fmt::Display for PayloadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PayloadError::UnknownVersion { found, expected } => {
                let name = if expected == CONTACT_STATE_V2_VERSION {
                    "ContactStateV2"
                } else {
                    "ContactState"
                };
                write!(f, "unknown {name} version {found} (expected {expected})")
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
            PayloadError::OutOfRange { field, contact } => match field {
                PayloadField::Jacobian => write!(
                    f,
                    "contacts[{contact}].jacobian has an entry beyond ±100 m (JACOBIAN_LIMIT)"
                ),
                PayloadField::TorqueMax => write!(f, "contacts[{contact}].torque_max outside (0, 1e6] N·m"),
                _ => write!(f, "contacts[{contact}].{field} outside [0, 1e8] N"),
            },
            PayloadError::InvertedNormalRange { contact } => {
                write!(f, "contacts[{contact}].normal_min exceeds normal_max")
            }
        }
    }
}

impl core::error::Error for PayloadError {}

#[inline]
fn all_finite(v: &[f64; 3]) -> bool {
    v[0].is_finite() && v[1].is_finite() && v[2].is_finite()
}

/// The part of a contact entry both versions share, and the checks of the version's own
/// fields (none for version 1).
trait Entry {
    fn in_contact(&self) -> u8;
    fn has_mu(&self) -> u8;
    fn position(&self) -> &[f64; 3];
    fn normal(&self) -> &[f64; 3];
    fn mu(&self) -> f64;
    /// The version's further flags, each 0 or 1.
    fn extra_flags(&self) -> [(PayloadField, u8); 2];
    /// The version's further checks, after the common ones.
    fn check_extra(&self, contact: u8) -> Result<(), PayloadError>;
}

/// The header of both versions.
trait State {
    type Entry: Entry;
    const VERSION: u32;
    fn version(&self) -> u32;
    fn contact_count(&self) -> u32;
    fn wrench_force(&self) -> &[f64; 3];
    fn wrench_torque(&self) -> &[f64; 3];
    fn entries(&self) -> &[Self::Entry];
}

macro_rules! entry_common {
    () => {
        #[inline]
        fn in_contact(&self) -> u8 {
            self.in_contact
        }
        #[inline]
        fn has_mu(&self) -> u8 {
            self.has_mu
        }
        #[inline]
        fn position(&self) -> &[f64; 3] {
            &self.position
        }
        #[inline]
        fn normal(&self) -> &[f64; 3] {
            &self.normal
        }
        #[inline]
        fn mu(&self) -> f64 {
            self.mu
        }
    };
}

macro_rules! state_common {
    ($entry:ty, $version:expr) => {
        type Entry = $entry;
        const VERSION: u32 = $version;
        #[inline]
        fn version(&self) -> u32 {
            self.version
        }
        #[inline]
        fn contact_count(&self) -> u32 {
            self.contact_count
        }
        #[inline]
        fn wrench_force(&self) -> &[f64; 3] {
            &self.wrench_force
        }
        #[inline]
        fn wrench_torque(&self) -> &[f64; 3] {
            &self.wrench_torque
        }
        #[inline]
        fn entries(&self) -> &[$entry] {
            self.active_contacts()
        }
    };
}

impl Entry for ContactSample {
    entry_common!();
    #[inline]
    fn extra_flags(&self) -> [(PayloadField, u8); 2] {
        [(PayloadField::HasMu, 0); 2]
    }
    #[inline]
    fn check_extra(&self, _contact: u8) -> Result<(), PayloadError> {
        Ok(())
    }
}

impl Entry for ContactSampleV2 {
    entry_common!();
    #[inline]
    fn extra_flags(&self) -> [(PayloadField, u8); 2] {
        [
            (PayloadField::HasNormalRange, self.has_normal_range),
            (PayloadField::HasLeg, self.has_leg),
        ]
    }
    fn check_extra(&self, contact: u8) -> Result<(), PayloadError> {
        if self.has_normal_range == 1 {
            let range = [
                (PayloadField::NormalMin, self.normal_min),
                (PayloadField::NormalMax, self.normal_max),
            ];
            for (field, v) in range {
                if !v.is_finite() {
                    return Err(PayloadError::NonFinite {
                        field,
                        contact: Some(contact),
                    });
                }
            }
            for (field, v) in range {
                if !(0.0..=FORCE_LIMIT).contains(&v) {
                    return Err(PayloadError::OutOfRange { field, contact });
                }
            }
            if self.normal_min > self.normal_max {
                return Err(PayloadError::InvertedNormalRange { contact });
            }
        }
        if self.has_leg == 1 {
            if !self.jacobian.iter().all(|x| x.is_finite()) {
                return Err(PayloadError::NonFinite {
                    field: PayloadField::Jacobian,
                    contact: Some(contact),
                });
            }
            if self.jacobian.iter().any(|x| x.abs() > JACOBIAN_LIMIT) {
                return Err(PayloadError::OutOfRange {
                    field: PayloadField::Jacobian,
                    contact,
                });
            }
            if !all_finite(&self.torque_max) {
                return Err(PayloadError::NonFinite {
                    field: PayloadField::TorqueMax,
                    contact: Some(contact),
                });
            }
            if !self.torque_max.iter().all(|&t| t > 0.0 && t <= JOINT_TORQUE_LIMIT) {
                return Err(PayloadError::OutOfRange {
                    field: PayloadField::TorqueMax,
                    contact,
                });
            }
        }
        Ok(())
    }
}

impl State for ContactState {
    state_common!(ContactSample, CONTACT_STATE_VERSION);
}

impl State for ContactStateV2 {
    state_common!(ContactSampleV2, CONTACT_STATE_V2_VERSION);
}

fn flag(field: PayloadField, contact: u8, value: u8) -> Result<(), PayloadError> {
    if value > 1 {
        return Err(PayloadError::InvalidFlag { field, contact, value });
    }
    Ok(())
}

/// The checks of both versions, in the order of [`ContactState::validate`].
fn validate_state<S: State>(s: &S) -> Result<(), PayloadError> {
    if s.version() != S::VERSION {
        return Err(PayloadError::UnknownVersion {
            found: s.version(),
            expected: S::VERSION,
        });
    }
    if s.contact_count() as usize > MAX_CONTACTS {
        return Err(PayloadError::TooManyContacts(s.contact_count()));
    }
    if !all_finite(s.wrench_force()) {
        return Err(PayloadError::NonFinite {
            field: PayloadField::WrenchForce,
            contact: None,
        });
    }
    if !all_finite(s.wrench_torque()) {
        return Err(PayloadError::NonFinite {
            field: PayloadField::WrenchTorque,
            contact: None,
        });
    }
    for (i, c) in s.entries().iter().enumerate() {
        let contact = i as u8;
        flag(PayloadField::InContact, contact, c.in_contact())?;
        flag(PayloadField::HasMu, contact, c.has_mu())?;
        for (field, value) in c.extra_flags() {
            flag(field, contact, value)?;
        }
        if !all_finite(c.position()) {
            return Err(PayloadError::NonFinite {
                field: PayloadField::Position,
                contact: Some(contact),
            });
        }
        let n = c.normal();
        if !all_finite(n) {
            return Err(PayloadError::NonFinite {
                field: PayloadField::Normal,
                contact: Some(contact),
            });
        }
        if c.in_contact() == 1 {
            let n2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
            // The components are finite here, so n2 is never NaN (an overflow to +inf is
            // not zero and passes).
            if n2 < MIN_NORMAL_NORM * MIN_NORMAL_NORM {
                return Err(PayloadError::ZeroNormal { contact });
            }
        }
        if c.has_mu() == 1 {
            if !c.mu().is_finite() {
                return Err(PayloadError::NonFinite {
                    field: PayloadField::Mu,
                    contact: Some(contact),
                });
            }
            if c.mu() < 0.0 {
                return Err(PayloadError::NegativeMu { contact });
            }
        }
        c.check_extra(contact)?;
    }
    Ok(())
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
        validate_state(self)
    }
}

impl ContactStateV2 {
    /// Checks the sample before it is used: the checks of [`ContactState::validate`] (with
    /// `version == CONTACT_STATE_V2_VERSION`, and `has_normal_range`, `has_leg` also 0 or 1,
    /// after `has_mu`), then per contact, after its μ:
    /// - if `has_normal_range == 1`: `normal_min`, `normal_max` finite
    ///   ([`PayloadError::NonFinite`]), each within [0, [`FORCE_LIMIT`]] N
    ///   ([`PayloadError::OutOfRange`]), `normal_min <= normal_max`
    ///   ([`PayloadError::InvertedNormalRange`]);
    /// - if `has_leg == 1`: `jacobian` finite, every |entry| ≤ [`JACOBIAN_LIMIT`] m,
    ///   `torque_max` finite and each in (0, [`JOINT_TORQUE_LIMIT`]] N·m.
    ///
    /// Fields behind a 0 flag are not looked at. Real-time safe (no allocation, bounded work).
    pub fn validate(&self) -> Result<(), PayloadError> {
        validate_state(self)
    }
}
