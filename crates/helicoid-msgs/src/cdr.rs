//! CDR (de)serialisation exactly as RustDDS puts a message on the wire.
//!
//! A `ros2_client::Publisher<T>` writes through a RustDDS `DataWriterCdr<T>`, i.e. a
//! `DataWriter<T, CDRSerializerAdapter<T, LittleEndian>>`: the message body is produced by
//! the `cdr-encoding` crate (classic CDR / XCDR1, primitives aligned to their size counted
//! from the start of the body, strings as `u32` length including the NUL terminator, then
//! the bytes and the NUL, sequences as `u32` count then elements, no trailing padding) and
//! the RTPS serialized payload prefixes it with the 4-byte encapsulation header
//! `00 01 00 00`: representation identifier CDR_LE, representation options zero.
//! [`to_payload`] calls that same adapter, so its bytes are the bytes a peer receives.

use ros2_client::dds::rustdds::{
    no_key::SerializerAdapter,
    serialization::{deserialize_from_cdr_with_rep_id, CDRSerializerAdapter},
    RepresentationIdentifier,
};
use serde::{de::DeserializeOwned, Serialize};

/// Error of the CDR encoder/decoder (`cdr_encoding::Error`).
pub use ros2_client::dds::rustdds::serialization::Error as CdrError;

/// Encapsulation header of a little-endian plain-CDR payload (CDR_LE, options 0).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Length of the encapsulation header in bytes.
pub const HEADER_LEN: usize = 4;

/// Why a payload could not be decoded.
#[derive(Debug)]
pub enum DecodeError {
    /// Fewer than [`HEADER_LEN`] bytes.
    TooShort(usize),
    /// The representation identifier is not plain CDR (`00 00` big endian, `00 01` little).
    UnsupportedEncapsulation([u8; 2]),
    /// The body is not a valid CDR encoding of the type.
    Cdr(CdrError),
    /// The body has more bytes after the message than the at most 3 padding bytes that
    /// other DDS implementations append to reach a multiple of 4.
    TrailingBytes {
        /// Bytes the message used.
        consumed: usize,
        /// Bytes in the body.
        len: usize,
    },
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::TooShort(n) => write!(f, "CDR payload of {n} bytes has no encapsulation header"),
            Self::UnsupportedEncapsulation(id) => {
                write!(f, "unsupported encapsulation {:02x} {:02x}", id[0], id[1])
            }
            Self::Cdr(e) => write!(f, "CDR decoding failed: {e}"),
            Self::TrailingBytes { consumed, len } => {
                write!(f, "CDR body of {len} bytes has the message in only {consumed}")
            }
        }
    }
}

impl std::error::Error for DecodeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Cdr(e) => Some(e),
            _ => None,
        }
    }
}

/// The CDR body of `msg` (no encapsulation header), little endian, exactly as the
/// RustDDS writer of a `ros2_client::Publisher<T>` serialises it.
pub fn to_body<T: Serialize>(msg: &T) -> Result<Vec<u8>, CdrError> {
    <CDRSerializerAdapter<T> as SerializerAdapter<T>>::to_bytes(msg).map(Vec::from)
}

/// The serialized payload of `msg` as it travels in an RTPS DATA submessage:
/// [`CDR_LE_HEADER`] followed by [`to_body`]. This is also the format of a ROS 2 bag
/// record and of `rosbags`' `Typestore.serialize_cdr(..., little_endian=True)`.
pub fn to_payload<T: Serialize>(msg: &T) -> Result<Vec<u8>, CdrError> {
    debug_assert_eq!(
        <CDRSerializerAdapter<T> as SerializerAdapter<T>>::output_encoding(),
        RepresentationIdentifier::CDR_LE
    );
    let body = to_body(msg)?;
    let mut out = Vec::with_capacity(HEADER_LEN + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes a serialized payload (encapsulation header + plain CDR, either byte order).
///
/// Up to 3 trailing padding bytes are accepted; anything more is an error, so that a
/// payload of another type or of a different field layout is not silently accepted.
pub fn from_payload<T: DeserializeOwned>(payload: &[u8]) -> Result<T, DecodeError> {
    if payload.len() < HEADER_LEN {
        return Err(DecodeError::TooShort(payload.len()));
    }
    let id = RepresentationIdentifier::from_bytes(&payload[..2]).ok();
    let rep_id = match id {
        Some(RepresentationIdentifier::CDR_LE) => RepresentationIdentifier::CDR_LE,
        Some(RepresentationIdentifier::CDR_BE) => RepresentationIdentifier::CDR_BE,
        _ => return Err(DecodeError::UnsupportedEncapsulation([payload[0], payload[1]])),
    };
    let body = &payload[HEADER_LEN..];
    let (msg, consumed) = deserialize_from_cdr_with_rep_id(body, rep_id).map_err(DecodeError::Cdr)?;
    if body.len() > consumed + 3 {
        return Err(DecodeError::TrailingBytes {
            consumed,
            len: body.len(),
        });
    }
    Ok(msg)
}
