//! `geometry_msgs`: [`Point`], [`Vector3`], [`Quaternion`], [`Pose`] and [`Wrench`].
//!
//! Units are those of the field using the type (the `.msg` files of `geometry_msgs` leave
//! them to the user); the conventional ones are given per field.

use serde::{Deserialize, Serialize};

use crate::ros_message;

/// `geometry_msgs/msg/Point`: a position in free space.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    /// x coordinate, normally in metres (m), in the frame of the enclosing message.
    pub x: f64,
    /// y coordinate, normally in metres (m).
    pub y: f64,
    /// z coordinate, normally in metres (m).
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point");

impl Point {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl From<[f64; 3]> for Point {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

impl From<Point> for [f64; 3] {
    fn from(p: Point) -> Self {
        [p.x, p.y, p.z]
    }
}

/// `geometry_msgs/msg/Vector3`: a free vector (a force, a direction, a scale...).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Vector3 {
    /// x component, in the unit of the enclosing field (e.g. N for a force).
    pub x: f64,
    /// y component, same unit.
    pub y: f64,
    /// z component, same unit.
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3");

impl Vector3 {
    /// The zero vector.
    pub const ZERO: Vector3 = Vector3 { x: 0.0, y: 0.0, z: 0.0 };

    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl From<[f64; 3]> for Vector3 {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

impl From<Vector3> for [f64; 3] {
    fn from(v: Vector3) -> Self {
        [v.x, v.y, v.z]
    }
}

/// `geometry_msgs/msg/Quaternion`: an orientation, `x i + y j + z k + w`.
///
/// Defaults to the identity rotation (`w = 1`), the default of the ROS `.msg` file.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Quaternion {
    /// i component, dimensionless.
    pub x: f64,
    /// j component, dimensionless.
    pub y: f64,
    /// k component, dimensionless.
    pub z: f64,
    /// Real part, dimensionless.
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs", "Quaternion");

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A quaternion from its components (not normalised here).
    pub const fn new(x: f64, y: f64, z: f64, w: f64) -> Self {
        Self { x, y, z, w }
    }
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// `geometry_msgs/msg/Pose`: position and orientation.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Position, normally in metres (m).
    pub position: Point,
    /// Orientation (unit quaternion).
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs", "Pose");

/// `geometry_msgs/msg/Wrench`: a force and a torque.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force, in newtons (N).
    pub force: Vector3,
    /// Torque (moment), in newton metres (N m), about the point the enclosing message names.
    pub torque: Vector3,
}
ros_message!(Wrench, "geometry_msgs", "Wrench");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr;

    #[test]
    fn quaternion_defaults_to_identity() {
        assert_eq!(Quaternion::default(), Quaternion::new(0.0, 0.0, 0.0, 1.0));
        assert_eq!(Pose::default().orientation, Quaternion::IDENTITY);
    }

    #[test]
    fn vector3_wire_layout() {
        let body = cdr::to_body(&Vector3::new(1.0, -2.0, 0.5)).unwrap();
        let mut want = Vec::new();
        for v in [1.0f64, -2.0, 0.5] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(body, want);
    }

    #[test]
    fn array_conversions() {
        let p: Point = [1.0, 2.0, 3.0].into();
        assert_eq!(<[f64; 3]>::from(p), [1.0, 2.0, 3.0]);
        let v: Vector3 = [4.0, 5.0, 6.0].into();
        assert_eq!(<[f64; 3]>::from(v), [4.0, 5.0, 6.0]);
    }
}
