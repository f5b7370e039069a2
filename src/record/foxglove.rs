//! The optional `/foxglove/particles` channel (`powder simulate --foxglove`): each particle
//! frame once more as a `foxglove.PointCloud` in protobuf, so Foxglove, and Rerun's own MCAP
//! import (which maps that schema onto Points3D), open a powder log with no powder installed.
//!
//! The schema record holds a serialized `google.protobuf.FileDescriptorSet` of
//! `foxglove/PointCloud.proto` and every file it imports, as the MCAP well-known
//! `protobuf` schema encoding requires; it is built here from prost-types descriptors
//! rather than shipped as an opaque blob. Field numbers and types follow the published
//! Foxglove schemas (foxglove/schemas, `PointCloud`, `PackedElementField`, `Pose`,
//! `Vector3`, `Quaternion`).
//!
//! Each point packs x, y, z, vx, vy, vz, density, pressure, phi (float32), id (uint32) and
//! phase (uint8): 41 bytes, little-endian, in that order.

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use super::frame::ParticleFrame;

/// Topic of the Foxglove copy of the particle frames.
pub const TOPIC_FOXGLOVE_PARTICLES: &str = "/foxglove/particles";
/// Schema name: the fully qualified protobuf message name.
pub const SCHEMA_NAME: &str = "foxglove.PointCloud";
/// MCAP well-known schema and message encoding.
pub const ENCODING: &str = "protobuf";
/// Frame of reference of the points (the scene's own axes).
pub const FRAME_ID: &str = "world";

/// foxglove.PackedElementField.NumericType values used here.
const UINT8: i32 = 1;
const UINT32: i32 = 5;
const FLOAT32: i32 = 7;

/// The packed point layout: (name, byte offset, numeric type).
pub const POINT_FIELDS: [(&str, u32, i32); 11] = [
    ("x", 0, FLOAT32),
    ("y", 4, FLOAT32),
    ("z", 8, FLOAT32),
    ("vx", 12, FLOAT32),
    ("vy", 16, FLOAT32),
    ("vz", 20, FLOAT32),
    ("density", 24, FLOAT32),
    ("pressure", 28, FLOAT32),
    ("phi", 32, FLOAT32),
    ("id", 36, UINT32),
    ("phase", 40, UINT8),
];
/// Bytes per point.
pub const POINT_STRIDE: u32 = 41;

#[derive(Clone, PartialEq, Message)]
struct Vector3 {
    #[prost(double, tag = "1")]
    x: f64,
    #[prost(double, tag = "2")]
    y: f64,
    #[prost(double, tag = "3")]
    z: f64,
}

#[derive(Clone, PartialEq, Message)]
struct Quaternion {
    #[prost(double, tag = "1")]
    x: f64,
    #[prost(double, tag = "2")]
    y: f64,
    #[prost(double, tag = "3")]
    z: f64,
    #[prost(double, tag = "4")]
    w: f64,
}

#[derive(Clone, PartialEq, Message)]
struct Pose {
    #[prost(message, optional, tag = "1")]
    position: Option<Vector3>,
    #[prost(message, optional, tag = "2")]
    orientation: Option<Quaternion>,
}

#[derive(Clone, PartialEq, Message)]
struct PackedElementField {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(fixed32, tag = "2")]
    offset: u32,
    #[prost(int32, tag = "3")]
    r#type: i32,
}

#[derive(Clone, PartialEq, Message)]
struct PointCloud {
    #[prost(message, optional, tag = "1")]
    timestamp: Option<prost_types::Timestamp>,
    #[prost(string, tag = "2")]
    frame_id: String,
    #[prost(message, optional, tag = "3")]
    pose: Option<Pose>,
    #[prost(fixed32, tag = "4")]
    point_stride: u32,
    #[prost(message, repeated, tag = "5")]
    fields: Vec<PackedElementField>,
    #[prost(bytes = "vec", tag = "6")]
    data: Vec<u8>,
}

/// One frame as a serialized `foxglove.PointCloud`; the timestamp is the simulation time
/// (seconds and nanoseconds since the start of the run).
pub fn encode_point_cloud(f: &ParticleFrame) -> Vec<u8> {
    let mut data = Vec::with_capacity(f.len() * POINT_STRIDE as usize);
    for i in 0..f.len() {
        let floats = [
            f.position[i][0],
            f.position[i][1],
            f.position[i][2],
            f.velocity[i][0],
            f.velocity[i][1],
            f.velocity[i][2],
            f.density[i],
            f.pressure[i],
            f.phi[i],
        ];
        floats.iter().for_each(|x| data.extend_from_slice(&x.to_le_bytes()));
        data.extend_from_slice(&f.id[i].to_le_bytes());
        data.push(f.phase[i]);
    }
    let ns = super::time_to_ns(f.t);
    let msg = PointCloud {
        timestamp: Some(prost_types::Timestamp { seconds: (ns / 1_000_000_000) as i64, nanos: (ns % 1_000_000_000) as i32 }),
        frame_id: FRAME_ID.into(),
        pose: Some(Pose {
            position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
        point_stride: POINT_STRIDE,
        fields: POINT_FIELDS.iter().map(|&(n, o, t)| PackedElementField { name: n.into(), offset: o, r#type: t }).collect(),
        data,
    };
    msg.encode_to_vec()
}

fn field(name: &str, number: i32, ty: Type, type_name: Option<&str>, repeated: bool) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(if repeated { Label::Repeated } else { Label::Optional } as i32),
        r#type: Some(ty as i32),
        type_name: type_name.map(String::from),
        json_name: Some(name.into()),
        ..Default::default()
    }
}

fn message(name: &str, fields: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto { name: Some(name.into()), field: fields, ..Default::default() }
}

fn file(name: &str, package: &str, deps: &[&str], messages: Vec<DescriptorProto>) -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(name.into()),
        package: Some(package.into()),
        dependency: deps.iter().map(|d| d.to_string()).collect(),
        message_type: messages,
        syntax: Some("proto3".into()),
        ..Default::default()
    }
}

/// The serialized FileDescriptorSet of `foxglove.PointCloud` and its imports, dependencies
/// first.
pub fn schema_data() -> Vec<u8> {
    use Type::*;
    let timestamp = file(
        "google/protobuf/timestamp.proto",
        "google.protobuf",
        &[],
        vec![message("Timestamp", vec![field("seconds", 1, Int64, None, false), field("nanos", 2, Int32, None, false)])],
    );
    let vector3 = file(
        "foxglove/Vector3.proto",
        "foxglove",
        &[],
        vec![message("Vector3", ["x", "y", "z"].iter().zip(1..).map(|(n, k)| field(n, k, Double, None, false)).collect())],
    );
    let quaternion = file(
        "foxglove/Quaternion.proto",
        "foxglove",
        &[],
        vec![message("Quaternion", ["x", "y", "z", "w"].iter().zip(1..).map(|(n, k)| field(n, k, Double, None, false)).collect())],
    );
    let pose = file(
        "foxglove/Pose.proto",
        "foxglove",
        &["foxglove/Quaternion.proto", "foxglove/Vector3.proto"],
        vec![message(
            "Pose",
            vec![
                field("position", 1, Message, Some(".foxglove.Vector3"), false),
                field("orientation", 2, Message, Some(".foxglove.Quaternion"), false),
            ],
        )],
    );
    let numeric = ["UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32", "FLOAT64"];
    let mut packed = message(
        "PackedElementField",
        vec![
            field("name", 1, String, None, false),
            field("offset", 2, Fixed32, None, false),
            field("type", 3, Enum, Some(".foxglove.PackedElementField.NumericType"), false),
        ],
    );
    packed.enum_type = vec![EnumDescriptorProto {
        name: Some("NumericType".into()),
        value: numeric
            .iter()
            .zip(0..)
            .map(|(n, k)| EnumValueDescriptorProto { name: Some(n.to_string()), number: Some(k), ..Default::default() })
            .collect(),
        ..Default::default()
    }];
    let packed = file("foxglove/PackedElementField.proto", "foxglove", &[], vec![packed]);
    let cloud = file(
        "foxglove/PointCloud.proto",
        "foxglove",
        &["foxglove/PackedElementField.proto", "foxglove/Pose.proto", "google/protobuf/timestamp.proto"],
        vec![message(
            "PointCloud",
            vec![
                field("timestamp", 1, Message, Some(".google.protobuf.Timestamp"), false),
                field("frame_id", 2, String, None, false),
                field("pose", 3, Message, Some(".foxglove.Pose"), false),
                field("point_stride", 4, Fixed32, None, false),
                field("fields", 5, Message, Some(".foxglove.PackedElementField"), true),
                field("data", 6, Bytes, None, false),
            ],
        )],
    );
    FileDescriptorSet { file: vec![timestamp, vector3, quaternion, pose, packed, cloud] }.encode_to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> ParticleFrame {
        ParticleFrame {
            t: 1.25,
            step: 7,
            id: vec![3, 9],
            position: vec![[1.0, 2.0, 3.0], [-1.0, 0.5, 0.25]],
            velocity: vec![[0.1, 0.2, 0.3], [0.0, -1.0, 0.0]],
            density: vec![1000.0, 999.5],
            pressure: vec![10.0, -2.0],
            phi: vec![1.0, 0.25],
            phase: vec![0, 1],
        }
    }

    #[test]
    fn point_cloud_round_trips_through_its_own_descriptor() {
        let bytes = encode_point_cloud(&frame());
        let pc = PointCloud::decode(bytes.as_slice()).unwrap();
        assert_eq!(pc.point_stride, POINT_STRIDE);
        assert_eq!(pc.data.len(), 2 * POINT_STRIDE as usize);
        let ts = pc.timestamp.unwrap();
        assert_eq!((ts.seconds, ts.nanos), (1, 250_000_000));
        // Second point's y, density and id, read at the offsets the fields declare.
        let at = |name: &str| POINT_FIELDS.iter().find(|f| f.0 == name).unwrap().1 as usize + POINT_STRIDE as usize;
        let f32_at = |o: usize| f32::from_le_bytes(pc.data[o..o + 4].try_into().unwrap());
        assert_eq!(f32_at(at("y")), 0.5);
        assert_eq!(f32_at(at("density")), 999.5);
        assert_eq!(u32::from_le_bytes(pc.data[at("id")..at("id") + 4].try_into().unwrap()), 9);
        assert_eq!(pc.data[at("phase")], 1);
        // The layout fills the stride exactly.
        let last = POINT_FIELDS.last().unwrap();
        assert_eq!(last.1 + 1, POINT_STRIDE);
    }

    #[test]
    fn descriptor_set_names_every_import() {
        let set = FileDescriptorSet::decode(schema_data().as_slice()).unwrap();
        let names: Vec<&str> = set.file.iter().map(|f| f.name()).collect();
        for f in &set.file {
            for d in &f.dependency {
                let pos = names.iter().position(|n| n == d).expect("import present");
                let me = names.iter().position(|n| *n == f.name()).unwrap();
                assert!(pos < me, "{d} must come before {}", f.name());
            }
        }
        assert_eq!(names.last(), Some(&"foxglove/PointCloud.proto"));
    }
}
