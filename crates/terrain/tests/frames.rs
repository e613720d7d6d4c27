//! The map frame's transform against the closed forms it replaces: a ROS map's origin and yaw,
//! and a raster's affine; and its inverse against itself.

#![allow(clippy::unwrap_used, reason = "tests")]

use proptest::prelude::*;
use terrawatt_terrain::{MapFrame, Point};

/// The ROS world position of a map-frame point, written out (map_server's convention: the
/// origin is the lower-left corner, the image's v axis runs up, the map frame's y down).
fn ros_closed_form(origin: (f64, f64, f64), height_m: f64, x: f64, y: f64) -> (f64, f64) {
    let (ox, oy, yaw) = origin;
    let (u, v) = (x, height_m - y);
    (ox + yaw.cos() * u - yaw.sin() * v, oy + yaw.sin() * u + yaw.cos() * v)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_ros_frame_is_map_servers_placement_and_inverts(
        ox in -1e4f64..1e4, oy in -1e4f64..1e4, yaw in -7.0f64..7.0, height_m in 0.05f64..2000.0,
        x in 0.0f64..2000.0, y in 0.0f64..2000.0,
    ) {
        let frame = MapFrame::ros((ox, oy, yaw), height_m).unwrap();
        let w = frame.to_world(Point::new(x, y));
        let (wx, wy) = ros_closed_form((ox, oy, yaw), height_m, x, y);
        prop_assert!((w.x - wx).abs() < 1e-9 && (w.y - wy).abs() < 1e-9, "{w} vs ({wx}, {wy})");
        let back = frame.to_map(w);
        prop_assert!((back.x - x).abs() < 1e-8 && (back.y - y).abs() < 1e-8, "{back} vs ({x}, {y})");
        // A rigid motion: distances are kept.
        let o = frame.to_world(Point::origin());
        prop_assert!(((w - o).norm() - x.hypot(y)).abs() < 1e-8);
        prop_assert!(frame.is_orthogonal());
    }

    #[test]
    fn a_raster_frame_is_its_affine_and_inverts(
        angle in -3.2f64..3.2, side in 0.01f64..100.0, cell in 0.01f64..100.0,
        d in -1e6f64..1e6, h in -1e7f64..1e7, i in 0.0f64..5000.0, j in 0.0f64..5000.0,
    ) {
        let (s, c) = angle.sin_cos();
        let t = [side * c, side * s, d, side * s, -side * c, h];
        let frame = MapFrame::raster(t, cell).unwrap();
        let w = frame.to_world(Point::new(i * cell, j * cell));
        let (x, y) = (t[0] * i + t[1] * j + t[2], t[3] * i + t[4] * j + t[5]);
        let tol = 1e-9 * (1.0 + x.abs().max(y.abs()));
        prop_assert!((w.x - x).abs() < tol && (w.y - y).abs() < tol, "{w} vs ({x}, {y})");
        let back = frame.to_map(w);
        let tol = 1e-6 * (1.0 + (i * cell).max(j * cell));
        prop_assert!((back.x - i * cell).abs() < tol && (back.y - j * cell).abs() < tol);
        let (sx, sy) = frame.scale();
        prop_assert!((sx - side / cell).abs() < 1e-12 * sx && (sy - side / cell).abs() < 1e-12 * sy);
    }
}

#[test]
fn unusable_transforms_are_refused() {
    for (t, what) in [
        ([1.0, 2.0, 0.0, 2.0, 4.0, 0.0], "invertible"),
        ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "invertible"),
        ([f64::NAN, 0.0, 0.0, 0.0, -1.0, 0.0], "finite"),
        ([1.0, 0.0, f64::INFINITY, 0.0, -1.0, 0.0], "finite"),
    ] {
        let e = MapFrame::raster(t, 1.0).unwrap_err().to_string();
        assert!(e.contains(what), "{t:?}: {e}");
    }
    assert!(MapFrame::raster([1.0, 0.0, 0.0, 0.0, -1.0, 0.0], 0.0).is_err());
    assert!(MapFrame::ros((0.0, 0.0, f64::NAN), 1.0).is_err());
}
