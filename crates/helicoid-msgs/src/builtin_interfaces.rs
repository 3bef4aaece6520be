//! `builtin_interfaces`: [`Time`] and [`Duration`].
//!
//! `ros2-client` has its own `builtin_interfaces::{Time, Duration}`, which serialise the same
//! (`int32 sec`, `uint32 nanosec`) but implement neither `Default` nor (for `Duration`)
//! `PartialEq`, and keep a nanosecond count in memory. These are the plain wire structs,
//! with lossless conversions to and from the `ros2-client` types.

use serde::{Deserialize, Serialize};

use crate::ros_message;

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// Splits a signed nanosecond count into whole seconds (floored, saturated to `i32`) and a
/// non-negative sub-second part, as rclcpp does.
fn split_nanos(nanos: i64) -> (i32, u32) {
    let sec = nanos.div_euclid(NANOS_PER_SEC);
    let nanosec = nanos.rem_euclid(NANOS_PER_SEC) as u32;
    if sec > i32::MAX as i64 {
        (i32::MAX, 999_999_999)
    } else if sec < i32::MIN as i64 {
        (i32::MIN, 0)
    } else {
        (sec as i32, nanosec)
    }
}

/// `builtin_interfaces/msg/Time`: a point in time (ROS time, normally since the Unix epoch).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Time {
    /// Whole seconds, in seconds (s); negative before the epoch.
    pub sec: i32,
    /// Sub-second part, in nanoseconds (ns), in `[0, 10^9)`.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces", "Time");

impl Time {
    /// Time zero (the epoch).
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };

    /// From the wire fields.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Self { sec, nanosec }
    }

    /// From nanoseconds since the epoch; saturates outside the `i32` seconds range.
    pub fn from_nanos(nanos: i64) -> Self {
        let (sec, nanosec) = split_nanos(nanos);
        Self { sec, nanosec }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
    }
}

impl From<ros2_client::builtin_interfaces::Time> for Time {
    fn from(t: ros2_client::builtin_interfaces::Time) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::builtin_interfaces::Time {
    fn from(t: Time) -> Self {
        ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
    }
}

impl From<ros2_client::ROSTime> for Time {
    fn from(t: ros2_client::ROSTime) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

/// `builtin_interfaces/msg/Duration`: a signed time span.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Duration {
    /// Whole seconds, in seconds (s), floored (negative for negative spans).
    pub sec: i32,
    /// Sub-second part, in nanoseconds (ns), in `[0, 10^9)`.
    pub nanosec: u32,
}
ros_message!(Duration, "builtin_interfaces", "Duration");

impl Duration {
    /// The zero span (for `Marker::lifetime`: forever).
    pub const ZERO: Duration = Duration { sec: 0, nanosec: 0 };

    /// From the wire fields.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Self { sec, nanosec }
    }

    /// From a signed nanosecond count; saturates outside the `i32` seconds range.
    pub fn from_nanos(nanos: i64) -> Self {
        let (sec, nanosec) = split_nanos(nanos);
        Self { sec, nanosec }
    }

    /// The span in nanoseconds.
    pub fn to_nanos(&self) -> i64 {
        self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
    }
}

impl From<std::time::Duration> for Duration {
    /// Saturates at `i32::MAX` seconds.
    fn from(d: std::time::Duration) -> Self {
        Duration::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
    }
}

impl From<ros2_client::builtin_interfaces::Duration> for Duration {
    fn from(d: ros2_client::builtin_interfaces::Duration) -> Self {
        Duration::from_nanos(d.to_nanos())
    }
}

impl From<Duration> for ros2_client::builtin_interfaces::Duration {
    fn from(d: Duration) -> Self {
        ros2_client::builtin_interfaces::Duration::from_nanos(d.to_nanos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr;

    #[test]
    fn nanos_round_trip_including_negative() {
        for n in [0, 1, -1, 1_500_000_000, -1_500_000_000, 1_700_000_000_123_456_789] {
            assert_eq!(Time::from_nanos(n).to_nanos(), n);
            assert_eq!(Duration::from_nanos(n).to_nanos(), n);
        }
        assert_eq!(Time::from_nanos(-1), Time::new(-1, 999_999_999));
        assert_eq!(Time::from_nanos(i64::MAX).sec, i32::MAX);
        assert_eq!(Duration::from_nanos(i64::MIN), Duration::new(i32::MIN, 0));
    }

    #[test]
    fn serialises_like_ros2_client_types() {
        for n in [0, 1_700_000_000_123_456_789, -2_500_000_000] {
            let ours = Time::from_nanos(n);
            let theirs = ros2_client::builtin_interfaces::Time::from(ours);
            assert_eq!(cdr::to_body(&ours).unwrap(), cdr::to_body(&theirs).unwrap());
            assert_eq!(Time::from(theirs), ours);

            let ours = Duration::from_nanos(n);
            let theirs = ros2_client::builtin_interfaces::Duration::from(ours);
            assert_eq!(cdr::to_body(&ours).unwrap(), cdr::to_body(&theirs).unwrap());
            assert_eq!(Duration::from(theirs), ours);
        }
    }

    #[test]
    fn wire_layout() {
        let t = Time::new(-2, 0x0102_0304);
        assert_eq!(
            cdr::to_body(&t).unwrap(),
            [0xfe, 0xff, 0xff, 0xff, 0x04, 0x03, 0x02, 0x01]
        );
    }

    #[test]
    fn from_std_duration() {
        let d = Duration::from(std::time::Duration::from_millis(2500));
        assert_eq!(d, Duration::new(2, 500_000_000));
    }
}
