//! The facet grid's nearest-point search gives the same point whatever its cell size (one cell
//! holding every facet is a brute-force search), and the same with any starting facet as with
//! none, for points around a refined cube with many shared edges and corners.

mod common;

use glam::DVec3;
use rockcut_systems::tool_geometry::{FacetGrid, ToolSurface};
use rockcut_systems::tools::ToolFacets;

/// A 10 mm cube, outward, refined to 1 mm edges.
fn refined_cube() -> ToolSurface {
    common::cube().refined(1e-3)
}

/// Points in a box 3 mm larger than the cube on every side, from a fixed LCG; every tenth on a
/// 0.5 mm lattice, where equally near facets are common.
fn points(n: usize) -> Vec<DVec3> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| {
            let p = DVec3::new(next(), next(), next()) * 0.016 - 0.003;
            if i % 10 == 0 {
                (p / 5e-4).round() * 5e-4
            } else {
                p
            }
        })
        .collect()
}

#[test]
fn the_nearest_facet_does_not_depend_on_the_cell_size_or_the_starting_facet() {
    let surface = refined_cube();
    let facets = surface.facets.len();
    assert!(facets > 1000, "{facets} facets");
    let reach = 3e-3;
    let brute = FacetGrid::build(&surface, 1.0);
    let grids = [1.5e-3, 2e-3, 3e-3].map(|cell| FacetGrid::build(&surface, cell));
    let within = |hit: Option<_>| {
        hit.filter(|h: &rockcut_systems::tool_geometry::SurfacePoint| h.distance <= reach)
    };
    let mut found = 0;
    for (n, p) in points(3000).into_iter().enumerate() {
        let expected = within(brute.closest(&surface, p, reach));
        found += usize::from(expected.is_some());
        for grid in &grids {
            assert_eq!(within(grid.closest(&surface, p, reach)), expected, "{p:?}");
            let hint = Some(n * 7919 % facets);
            let hinted = within(grid.closest_from(&surface, p, reach, hint));
            assert_eq!(hinted, expected, "{p:?} from facet {hint:?}");
        }
    }
    assert!(found > 1000, "{found} points within reach");
}

/// The tool's kept bound on the reach is the reach, and stays at least the reach as vertices
/// move out and in.
#[test]
fn the_kept_reach_bounds_the_surface_as_vertices_move() {
    let surface = refined_cube();
    let mut facets = ToolFacets::new(surface.clone(), 2e-3);
    assert_eq!(facets.reach_bound(), surface.reach());
    let farthest = (0..surface.vertices.len())
        .max_by(|&a, &b| {
            surface.vertices[a]
                .length()
                .total_cmp(&surface.vertices[b].length())
        })
        .expect("vertices");
    let mut vertices = surface.vertices.clone();
    vertices[farthest] *= 1.2;
    facets.move_vertices(vertices.clone(), &[farthest]);
    let out = facets.surface.reach();
    assert!(out > surface.reach());
    assert_eq!(facets.reach_bound(), out);
    vertices[farthest] *= 0.5;
    facets.move_vertices(vertices, &[farthest]);
    assert!(facets.reach_bound() >= facets.surface.reach());
    assert!(facets.surface.reach() < out);
}
