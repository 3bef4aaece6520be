//! Values of the loop as ROS message values: vectors, points and times.

use helicoid_msgs::{
    builtin_interfaces::Time,
    geometry_msgs::{Point, Vector3 as RosVector3},
};
use nalgebra::Vector3;

pub(super) fn v3(v: &Vector3<f64>) -> RosVector3 {
    RosVector3::new(v.x, v.y, v.z)
}

pub(super) fn p3(v: &Vector3<f64>) -> Point {
    Point::new(v.x, v.y, v.z)
}

/// ns since the Unix epoch as a ROS time (saturating).
pub fn time_from_ns(ns: i64) -> Time {
    Time::from_nanos(ns)
}

/// CLOCK_REALTIME now, as a ROS time.
pub fn wall_now() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0);
    Time::from_nanos(ns)
}
