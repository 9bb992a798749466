//! The vertex count a wear resolution would give, estimated without refining (the scene check
//! refuses a resolution on it), against the refinement itself: exact for a 2D outline, close for
//! a 3D mesh, whole or refined only in part.

mod common;

use common::cube;
use glam::DVec3;
use rockcut_systems::tool_geometry::ToolSurface;

/// The estimate over the vertex count of the refined surface.
fn ratio(surface: &ToolSurface, max_edge: f64, zone: &dyn Fn(DVec3) -> bool) -> f64 {
    let estimate = surface.refined_vertex_estimate(max_edge, zone);
    let refined = surface.refined_within(max_edge, zone).vertices.len() as f64;
    estimate / refined
}

#[test]
fn a_2d_outline_is_counted_exactly() {
    // A 40-sided polygon of radius 5 mm, refined to 0.1 mm everywhere and on one side.
    let points = (0..40)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 40.0;
            5e-3 * DVec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let outline = ToolSurface::polyline(points).unwrap();
    assert_eq!(ratio(&outline, 1e-4, &|_| true), 1.0);
    assert_eq!(ratio(&outline, 1e-4, &|p| p.x > 0.0), 1.0);
}

#[test]
fn a_3d_mesh_is_counted_within_a_quarter() {
    let cube = cube();
    for max_edge in [2e-3, 1e-3, 0.5e-3] {
        let whole = ratio(&cube, max_edge, &|_| true);
        let half = ratio(&cube, max_edge, &|p| p.x < 5e-3);
        for (r, part) in [(whole, "whole"), (half, "half")] {
            assert!((0.75..1.25).contains(&r), "{part} at {max_edge} m: {r}");
        }
    }
}
