//! `std_msgs`: [`Header`] and [`ColorRGBA`].

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `std_msgs/msg/Header`: timestamp and coordinate frame of the data in a message.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Header {
    /// Time the data refers to (ROS time).
    pub stamp: Time,
    /// Name of the coordinate frame the data is expressed in (e.g. `"base_link"`).
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `std_msgs/msg/ColorRGBA`: a colour, each channel in `[0, 1]`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct ColorRGBA {
    /// Red, dimensionless in `[0, 1]`.
    pub r: f32,
    /// Green, dimensionless in `[0, 1]`.
    pub g: f32,
    /// Blue, dimensionless in `[0, 1]`.
    pub b: f32,
    /// Opacity (alpha), dimensionless in `[0, 1]`; 0 is invisible in RViz.
    pub a: f32,
}
ros_message!(ColorRGBA, "std_msgs", "ColorRGBA");

impl ColorRGBA {
    /// A colour from its channels.
    pub const fn new(r: f32, g: f32, b: f32, a: f32) -> Self {
        Self { r, g, b, a }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr;

    #[test]
    fn header_wire_layout() {
        let h = Header::new(Time::new(1, 2), "ab");
        assert_eq!(
            cdr::to_payload(&h).unwrap(),
            [
                0, 1, 0, 0, // encapsulation CDR_LE
                1, 0, 0, 0, // stamp.sec
                2, 0, 0, 0, // stamp.nanosec
                3, 0, 0, 0, b'a', b'b', 0, // frame_id: length with NUL, bytes, NUL
            ]
        );
        assert_eq!(cdr::from_payload::<Header>(&cdr::to_payload(&h).unwrap()).unwrap(), h);
    }
}
