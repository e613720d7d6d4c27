//! The `ros2msg` schemas of the messages this crate writes, as rosbag2 stores them in MCAP.

use crate::{geometry_msgs, grid_map_msgs, nav_msgs, std_msgs};

const SEPARATOR: &str = "================================================================================\n";

/// A type's own `ros2msg` definition (its fields), from the file of its package.
fn definition(name: &str) -> Option<&'static str> {
    std_msgs::definition(name)
        .or_else(|| geometry_msgs::definition(name))
        .or_else(|| nav_msgs::definition(name))
        .or_else(|| grid_map_msgs::definition(name))
}

/// The types a message's fields use, directly or not, in the order rosbag2 lists them.
fn dependencies(name: &str) -> Option<&'static [&'static str]> {
    const POSE: [&str; 3] = ["geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"];
    Some(match name {
        "nav_msgs/msg/OccupancyGrid" => {
            &["std_msgs/Header", "builtin_interfaces/Time", "nav_msgs/MapMetaData", POSE[0], POSE[1], POSE[2]]
        }
        "nav_msgs/msg/Path" => {
            &["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseStamped", POSE[0], POSE[1], POSE[2]]
        }
        "geometry_msgs/msg/PoseStamped" => &["std_msgs/Header", "builtin_interfaces/Time", POSE[0], POSE[1], POSE[2]],
        "grid_map_msgs/msg/GridMap" => &[
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "grid_map_msgs/GridMapInfo",
            POSE[0],
            POSE[1],
            POSE[2],
            "std_msgs/Float32MultiArray",
            "std_msgs/MultiArrayLayout",
            "std_msgs/MultiArrayDimension",
        ],
        _ => return None,
    })
}

/// The messages this crate writes, each with a full schema ([`schema`]).
pub const WRITTEN_TYPES: [&str; 4] =
    ["nav_msgs/msg/OccupancyGrid", "nav_msgs/msg/Path", "geometry_msgs/msg/PoseStamped", "grid_map_msgs/msg/GridMap"];

/// The full `ros2msg` schema of a message: its definition, then each dependency after a line of
/// `=` and `MSG: package/Type`, as rosbag2 writes them; `None` for a type this crate does not
/// write.
pub fn schema(name: &str) -> Option<String> {
    let deps = dependencies(name)?;
    let mut s = definition(name)?.to_owned();
    for d in deps {
        s.push_str(SEPARATOR);
        s.push_str("MSG: ");
        s.push_str(d);
        s.push('\n');
        s.push_str(definition(d)?);
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every schema defines its message and every message type its fields use, once.
    #[test]
    fn schemas_are_closed_over_their_field_types() {
        for name in WRITTEN_TYPES {
            let text = schema(name).unwrap_or_else(|| panic!("{name}: no schema"));
            let parts: Vec<&str> = text.split(SEPARATOR).collect();
            assert!(!parts[0].is_empty(), "{name}: no definition");
            let mut defined: Vec<String> = Vec::new();
            for p in &parts[1..] {
                let first = p.lines().next().unwrap_or("");
                let dep = first.strip_prefix("MSG: ").unwrap_or_else(|| panic!("{name}: {first:?}"));
                assert!(!p.lines().nth(1).unwrap_or("").is_empty(), "{name}: {dep} has no definition");
                assert!(!defined.contains(&dep.to_owned()), "{name}: {dep} twice");
                defined.push(dep.to_owned());
            }
            for p in &parts {
                for line in p.lines().filter(|l| !l.starts_with("MSG: ")) {
                    let ty = line.split_whitespace().next().unwrap_or("").trim_end_matches("[]");
                    if ty.contains('/') {
                        assert!(defined.iter().any(|d| d == ty), "{name}: {ty} is used but not defined");
                    }
                }
            }
        }
        assert_eq!(schema("sensor_msgs/msg/BatteryState"), None, "read, not written");
    }
}
