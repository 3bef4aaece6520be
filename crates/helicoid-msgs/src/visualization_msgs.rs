//! `visualization_msgs`: [`Marker`], [`MarkerArray`] and the two types `Marker` embeds,
//! [`UVCoordinate`] and [`MeshFile`].
//!
//! After ROS 2 Jazzy (`visualization_msgs` 5.3). Humble's `Marker` has the same fields in
//! the same order and lacks only the constant [`Marker::ARROW_STRIP`].

use serde::{Deserialize, Serialize};

use crate::{
    builtin_interfaces::Duration,
    geometry_msgs::{Point, Pose, Vector3},
    ros_message,
    sensor_msgs::CompressedImage,
    std_msgs::{ColorRGBA, Header},
};

/// `visualization_msgs/msg/Marker`: one RViz marker.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Marker {
    /// Stamp and frame of `pose` and `points`.
    pub header: Header,
    /// Namespace; together with `id` it identifies the marker.
    pub ns: String,
    /// Identifier within the namespace.
    pub id: i32,
    /// Shape: one of the type constants ([`Self::ARROW`] ... [`Self::ARROW_STRIP`]).
    pub r#type: i32,
    /// [`Self::ADD`] (= [`Self::MODIFY`]), [`Self::DELETE`] or [`Self::DELETEALL`].
    pub action: i32,
    /// Pose of the marker, position in metres (m), in `header.frame_id`.
    pub pose: Pose,
    /// Size, in metres (m); its meaning depends on `type` (e.g. for an arrow: shaft
    /// diameter, head diameter, head length).
    pub scale: Vector3,
    /// Colour of the whole marker (used when `colors` is empty).
    pub color: ColorRGBA,
    /// How long the marker lasts before being deleted automatically; zero is forever.
    pub lifetime: Duration,
    /// If true, the marker follows its frame instead of staying where it was drawn.
    pub frame_locked: bool,
    /// Points of list/strip types, in metres (m), relative to `pose`.
    pub points: Vec<Point>,
    /// Per-point colours (empty, or one per entry of `points`).
    pub colors: Vec<ColorRGBA>,
    /// URI of a texture image for `TRIANGLE_LIST` markers (empty for none).
    pub texture_resource: String,
    /// Embedded texture image, used when `texture_resource` is `embedded://...`.
    pub texture: CompressedImage,
    /// Texture coordinates, one per entry of `points`.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of `TEXT_VIEW_FACING` markers.
    pub text: String,
    /// URI of the mesh of `MESH_RESOURCE` markers.
    pub mesh_resource: String,
    /// Embedded mesh file, used when `mesh_resource` is `embedded://...`.
    pub mesh_file: MeshFile,
    /// Use the colours and materials of the mesh instead of `color`.
    pub mesh_use_embedded_materials: bool,
}
ros_message!(Marker, "visualization_msgs", "Marker");

impl Marker {
    /// Type: arrow.
    pub const ARROW: i32 = 0;
    /// Type: cube.
    pub const CUBE: i32 = 1;
    /// Type: sphere.
    pub const SPHERE: i32 = 2;
    /// Type: cylinder.
    pub const CYLINDER: i32 = 3;
    /// Type: line strip through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Type: one line per pair of `points`.
    pub const LINE_LIST: i32 = 5;
    /// Type: one cube per point.
    pub const CUBE_LIST: i32 = 6;
    /// Type: one sphere per point.
    pub const SPHERE_LIST: i32 = 7;
    /// Type: points.
    pub const POINTS: i32 = 8;
    /// Type: text facing the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Type: mesh given by `mesh_resource`.
    pub const MESH_RESOURCE: i32 = 10;
    /// Type: one triangle per three `points`.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Type: arrows between consecutive `points` (ROS 2 Jazzy and later).
    pub const ARROW_STRIP: i32 = 12;

    /// Action: add or modify.
    pub const ADD: i32 = 0;
    /// Action: same as [`Self::ADD`].
    pub const MODIFY: i32 = 0;
    /// Action: delete this marker.
    pub const DELETE: i32 = 2;
    /// Action: delete every marker (of this namespace, in recent RViz).
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`: markers published together.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}
ros_message!(MarkerArray, "visualization_msgs", "MarkerArray");

/// `visualization_msgs/msg/UVCoordinate`: a texture coordinate.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct UVCoordinate {
    /// Horizontal texture coordinate, dimensionless in `[0, 1]`.
    pub u: f32,
    /// Vertical texture coordinate, dimensionless in `[0, 1]`.
    pub v: f32,
}
ros_message!(UVCoordinate, "visualization_msgs", "UVCoordinate");

/// `visualization_msgs/msg/MeshFile`: a mesh file embedded in a marker.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct MeshFile {
    /// File name; its extension tells the format (e.g. `"foot.stl"`).
    pub filename: String,
    /// The file's contents, bytes.
    pub data: Vec<u8>,
}
ros_message!(MeshFile, "visualization_msgs", "MeshFile");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr;

    #[test]
    fn marker_round_trip() {
        let m = Marker {
            ns: "forces".into(),
            id: 3,
            r#type: Marker::LINE_LIST,
            points: vec![Point::new(0.0, 0.0, 0.0), Point::new(0.1, 0.2, 0.3)],
            colors: vec![ColorRGBA::new(1.0, 0.0, 0.0, 1.0); 2],
            texture: CompressedImage {
                format: "png".into(),
                data: vec![1, 2, 3],
                ..Default::default()
            },
            uv_coordinates: vec![UVCoordinate { u: 0.5, v: 0.25 }],
            mesh_file: MeshFile {
                filename: "a.stl".into(),
                data: vec![9; 5],
            },
            mesh_use_embedded_materials: true,
            ..Default::default()
        };
        let arr = MarkerArray {
            markers: vec![m.clone(), Marker::default()],
        };
        let bytes = cdr::to_payload(&arr).unwrap();
        assert_eq!(cdr::from_payload::<MarkerArray>(&bytes).unwrap(), arr);
        // A default marker has an identity orientation (w = 1), as in ROS.
        assert_eq!(arr.markers[1].pose.orientation.w, 1.0);
    }
}
