//! `sensor_msgs`: only [`CompressedImage`], a field of `visualization_msgs/Marker`.

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `sensor_msgs/msg/CompressedImage`: an image in a compressed format.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct CompressedImage {
    /// Acquisition time and camera optical frame.
    pub header: Header,
    /// Compression format, e.g. `"jpeg"` or `"png"`.
    pub format: String,
    /// The compressed image, bytes.
    pub data: Vec<u8>,
}
ros_message!(CompressedImage, "sensor_msgs", "CompressedImage");
