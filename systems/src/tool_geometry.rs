//! Rigid tool surfaces: triangle meshes (3D) and closed polylines (2D) in the tool's body frame,
//! their checks, the closest point of a facet to a particle centre, and a cell grid over the
//! facets so that a particle only tests the facets near it.

use glam::DVec3;

use crate::params::Dimension;

/// A closed tool surface in body coordinates (m). In 3D `facets` are triangles with outward
/// (counter-clockwise seen from outside) winding; in 2D they are the segments `[a, b, b]` of a
/// counter-clockwise closed polyline in the x–y plane.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolSurface {
    pub dimension: Dimension,
    pub vertices: Vec<DVec3>,
    pub facets: Vec<[u32; 3]>,
}

/// Why a surface cannot be a rigid tool.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SurfaceError {
    Empty,
    /// A facet refers to a vertex that does not exist.
    BadIndex {
        facet: usize,
    },
    /// A triangle (or segment) of zero area (length).
    Degenerate {
        facet: usize,
    },
    /// An edge not shared by exactly two facets with opposite directions.
    Open {
        edges: usize,
    },
    /// The facets wind inwards: the enclosed volume (area) is negative.
    Inverted,
    /// Two segments of a polyline cross each other.
    SelfCrossing {
        segments: (usize, usize),
    },
}

impl std::fmt::Display for SurfaceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfaceError::Empty => write!(f, "the surface has no facets"),
            SurfaceError::BadIndex { facet } => write!(f, "facet {facet} refers to a vertex that does not exist"),
            SurfaceError::Degenerate { facet } => write!(f, "facet {facet} has zero area"),
            SurfaceError::Open { edges } => write!(
                f,
                "the surface is not closed: {edges} edges do not have exactly one opposite neighbour (a rigid tool needs a watertight mesh)"
            ),
            SurfaceError::Inverted => write!(
                f,
                "the surface is inside out (its facets wind inwards); reverse the vertex order of every facet"
            ),
            SurfaceError::SelfCrossing { segments: (a, b) } => write!(
                f,
                "the outline crosses itself (segment {a} crosses segment {b}); list the points in order around the tool's section"
            ),
        }
    }
}

impl ToolSurface {
    /// A checked triangle mesh.
    pub fn mesh(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<Self, SurfaceError> {
        let s = Self {
            dimension: Dimension::D3,
            vertices,
            facets: triangles,
        };
        s.check()?;
        Ok(s)
    }

    /// A closed polyline through `points` (x–y plane); either orientation is accepted and made
    /// counter-clockwise.
    pub fn polyline(points: Vec<DVec3>) -> Result<Self, SurfaceError> {
        let n = points.len() as u32;
        let mut s = Self {
            dimension: Dimension::D2,
            vertices: points
                .into_iter()
                .map(|p| DVec3::new(p.x, p.y, 0.0))
                .collect(),
            facets: (0..n).map(|k| [k, (k + 1) % n, (k + 1) % n]).collect(),
        };
        if n < 3 {
            return Err(SurfaceError::Empty);
        }
        if let Some(segments) = first_crossing(&s.vertices) {
            return Err(SurfaceError::SelfCrossing { segments });
        }
        if s.enclosed() < 0.0 {
            s.vertices.reverse();
        }
        s.check()?;
        Ok(s)
    }

    /// Signed enclosed volume (3D, m³) or area (2D, m²); positive for outward winding.
    pub fn enclosed(&self) -> f64 {
        self.enclosed_with(&self.vertices)
    }

    /// Facet `k`'s share of the enclosed volume (3D, a·(b×c)/6) or area (2D) with the vertices
    /// at `x`.
    pub fn facet_share(&self, x: &[DVec3], k: usize) -> f64 {
        let f = self.facets[k];
        let (a, b) = (x[f[0] as usize], x[f[1] as usize]);
        match self.dimension {
            Dimension::D3 => a.dot(b.cross(x[f[2] as usize])) / 6.0,
            Dimension::D2 => 0.5 * (a.x * b.y - b.x * a.y),
        }
    }

    /// [`ToolSurface::enclosed`] with the vertices moved to `vertices` (same facets).
    pub fn enclosed_with(&self, vertices: &[DVec3]) -> f64 {
        match self.dimension {
            Dimension::D3 => self
                .facets
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(|k| vertices[k as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum(),
            Dimension::D2 => self
                .facets
                .iter()
                .map(|f| {
                    let (a, b) = (vertices[f[0] as usize], vertices[f[1] as usize]);
                    0.5 * (a.x * b.y - b.x * a.y)
                })
                .sum(),
        }
    }

    fn check(&self) -> Result<(), SurfaceError> {
        if self.facets.is_empty() {
            return Err(SurfaceError::Empty);
        }
        let n = self.vertices.len() as u32;
        for (k, f) in self.facets.iter().enumerate() {
            if f.iter().any(|&v| v >= n) {
                return Err(SurfaceError::BadIndex { facet: k });
            }
            let [a, b, c] = f.map(|v| self.vertices[v as usize]);
            let size = match self.dimension {
                Dimension::D3 => (b - a).cross(c - a).length(),
                Dimension::D2 => (b - a).length(),
            };
            if size <= 0.0 {
                return Err(SurfaceError::Degenerate { facet: k });
            }
        }
        if self.dimension == Dimension::D3 {
            // Every directed edge must meet its reverse exactly once.
            let mut edges = std::collections::HashMap::<(u32, u32), i32>::new();
            for f in &self.facets {
                for e in 0..3 {
                    let (a, b) = (f[e], f[(e + 1) % 3]);
                    *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
                }
            }
            let mut uses = std::collections::HashMap::<(u32, u32), u32>::new();
            for f in &self.facets {
                for e in 0..3 {
                    let (a, b) = (f[e], f[(e + 1) % 3]);
                    *uses.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            let bad = edges
                .iter()
                .filter(|(k, &balance)| balance != 0 || uses[k] != 2)
                .count();
            if bad > 0 {
                return Err(SurfaceError::Open { edges: bad });
            }
        }
        if self.enclosed() <= 0.0 {
            return Err(SurfaceError::Inverted);
        }
        Ok(())
    }

    /// Corners of facet `k`.
    #[inline]
    pub fn corners(&self, k: usize) -> [DVec3; 3] {
        self.facets[k].map(|v| self.vertices[v as usize])
    }

    /// Outward unit normal of facet `k`.
    pub fn facet_normal(&self, k: usize) -> DVec3 {
        let [a, b, c] = self.corners(k);
        match self.dimension {
            Dimension::D3 => (b - a).cross(c - a).normalize(),
            Dimension::D2 => {
                let t = (b - a).normalize();
                DVec3::new(t.y, -t.x, 0.0)
            }
        }
    }

    /// Area of facet `k` (3D, m²) or length of segment `k` (2D, m: its area per metre of
    /// thickness).
    pub fn facet_size(&self, k: usize) -> f64 {
        let [a, b, c] = self.corners(k);
        match self.dimension {
            Dimension::D3 => 0.5 * (b - a).cross(c - a).length(),
            Dimension::D2 => a.distance(b),
        }
    }

    /// The exact surface area (m²; 2D the perimeter, m² per m of thickness).
    pub fn area(&self) -> f64 {
        (0..self.facets.len()).map(|k| self.facet_size(k)).sum()
    }

    /// Corners per facet: 3 for triangles, 2 for segments.
    pub fn corner_count(&self) -> usize {
        match self.dimension {
            Dimension::D3 => 3,
            Dimension::D2 => 2,
        }
    }

    /// The surface each vertex stands for: a third of its triangles' areas (2D: half its
    /// segments' lengths); they add up to [`ToolSurface::area`].
    pub fn vertex_areas(&self) -> Vec<f64> {
        let corners = self.corner_count();
        let mut areas = vec![0.0; self.vertices.len()];
        for (k, f) in self.facets.iter().enumerate() {
            let share = self.facet_size(k) / corners as f64;
            for &v in &f[..corners] {
                areas[v as usize] += share;
            }
        }
        areas
    }

    /// The shortest edge at each vertex (m).
    pub fn shortest_edges(&self) -> Vec<f64> {
        let corners = self.corner_count();
        let mut shortest = vec![f64::INFINITY; self.vertices.len()];
        for f in &self.facets {
            for e in 0..corners {
                let (a, b) = (f[e] as usize, f[(e + 1) % corners] as usize);
                let length = self.vertices[a].distance(self.vertices[b]);
                shortest[a] = shortest[a].min(length);
                shortest[b] = shortest[b].min(length);
            }
        }
        shortest
    }

    /// Barycentric weights of point `p` (on or near facet `k`) for the facet's corners; in 2D
    /// the third weight is 0. Clamped to the facet, they add up to 1.
    pub fn barycentric(&self, k: usize, p: DVec3) -> [f64; 3] {
        let [a, b, c] = self.corners(k);
        match self.dimension {
            Dimension::D2 => {
                let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                [1.0 - t, t, 0.0]
            }
            Dimension::D3 => {
                let (v0, v1, v2) = (b - a, c - a, p - a);
                let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
                let (d20, d21) = (v2.dot(v0), v2.dot(v1));
                let denom = d00 * d11 - d01 * d01;
                let v = ((d11 * d20 - d01 * d21) / denom).max(0.0);
                let w = ((d00 * d21 - d01 * d20) / denom).max(0.0);
                let u = (1.0 - v - w).max(0.0);
                let sum = u + v + w;
                [u / sum, v / sum, w / sum]
            }
        }
    }

    /// The same surface with no edge longer than `max_edge` (m): 2D segments are cut into
    /// equal parts, 3D edges are bisected longest first (each split halves the two triangles
    /// that share the edge, so the mesh stays closed and keeps its winding). The enclosed volume
    /// and the shape do not change; wear needs vertices where the contacts are.
    pub fn refined(&self, max_edge: f64) -> Self {
        self.refined_within(max_edge, &|_| true)
    }

    /// [`ToolSurface::refined`] only where it matters: a 2D segment is cut when one of its
    /// ends or its midpoint lies in `zone` (body frame); a 3D edge is bisected when it belongs
    /// to a triangle one of whose corners or edge midpoints lies in the zone. The rest keeps
    /// its facets. (Bisecting only the edges that touch the zone would leave a triangle's long
    /// edge outside it whole and bisect its other two forever, into ever thinner slivers.)
    pub fn refined_within(&self, max_edge: f64, zone: &dyn Fn(DVec3) -> bool) -> Self {
        match self.dimension {
            Dimension::D2 => {
                let mut points = Vec::new();
                for k in 0..self.facets.len() {
                    let [a, b, _] = self.corners(k);
                    let parts = if edge_touches(zone, a, b) {
                        (a.distance(b) / max_edge).ceil().max(1.0) as usize
                    } else {
                        1
                    };
                    points.extend((0..parts).map(|j| a.lerp(b, j as f64 / parts as f64)));
                }
                Self {
                    dimension: Dimension::D2,
                    facets: (0..points.len() as u32)
                        .map(|k| {
                            let next = (k + 1) % points.len() as u32;
                            [k, next, next]
                        })
                        .collect(),
                    vertices: points,
                }
            }
            Dimension::D3 => {
                let in_zone = |[a, b, c]: [DVec3; 3]| {
                    edge_touches(zone, a, b) || edge_touches(zone, b, c) || edge_touches(zone, c, a)
                };
                let mut s = self.clone();
                while s.bisect_long_edges(max_edge, &in_zone) {}
                s
            }
        }
    }

    /// About how many vertices [`ToolSurface::refined_within`] gives, found without refining:
    /// exact in 2D, where a segment the zone touches becomes ⌈L/h⌉ parts; in 3D a facet of area
    /// A becomes about 5·A·f/h² triangles, f the share of a lattice of points over it that lies
    /// in the zone (longest-edge bisection leaves triangles of edges h/2–h, about 0.2·h² each),
    /// and a closed surface has half as many vertices as triangles. A caller can refuse a
    /// resolution before it is allocated.
    pub fn refined_vertex_estimate(&self, max_edge: f64, zone: &dyn Fn(DVec3) -> bool) -> f64 {
        (0..self.facets.len())
            .map(|k| {
                let [a, b, c] = self.corners(k);
                match self.dimension {
                    Dimension::D2 if edge_touches(zone, a, b) => {
                        (a.distance(b) / max_edge).ceil().max(1.0)
                    }
                    Dimension::D2 => 1.0,
                    Dimension::D3 => {
                        let share = share_in_zone([a, b, c], zone);
                        (2.5 * self.facet_size(k) * share / (max_edge * max_edge)).max(0.5)
                    }
                }
            })
            .sum()
    }

    /// One pass of longest-first bisection over the edges longer than `max_edge` of the
    /// triangles that `refine_here` accepts, each triangle split at most once per pass; whether
    /// any edge was split.
    fn bisect_long_edges(
        &mut self,
        max_edge: f64,
        refine_here: &dyn Fn([DVec3; 3]) -> bool,
    ) -> bool {
        let mut edges = std::collections::HashMap::<(u32, u32), Vec<usize>>::new();
        for (k, f) in self.facets.iter().enumerate() {
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                edges.entry((a.min(b), a.max(b))).or_default().push(k);
            }
        }
        let length =
            |&(a, b): &(u32, u32)| self.vertices[a as usize].distance(self.vertices[b as usize]);
        let refined: Vec<bool> = (0..self.facets.len())
            .map(|k| refine_here(self.corners(k)))
            .collect();
        let mut long: Vec<((u32, u32), f64)> = edges
            .iter()
            .map(|(e, sharing)| (*e, length(e), sharing))
            .filter(|&(_, l, sharing)| l > max_edge && sharing.iter().any(|&k| refined[k]))
            .map(|(e, l, _)| (e, l))
            .collect();
        // Longest first; ties by vertex index so that the result does not depend on hashing.
        long.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
        let mut split = vec![false; self.facets.len()];
        let mut any = false;
        for ((a, b), _) in long {
            let sharing = &edges[&(a, b)];
            if sharing.iter().any(|&k| split[k]) {
                continue;
            }
            let m = self.vertices.len() as u32;
            self.vertices
                .push(0.5 * (self.vertices[a as usize] + self.vertices[b as usize]));
            for &k in sharing {
                split[k] = true;
                let f = self.facets[k];
                let e = (0..3)
                    .find(|&e| {
                        let (p, q) = (f[e], f[(e + 1) % 3]);
                        (p, q) == (a, b) || (p, q) == (b, a)
                    })
                    .expect("the facet has the edge");
                let (p, q, r) = (f[e], f[(e + 1) % 3], f[(e + 2) % 3]);
                self.facets[k] = [p, m, r];
                self.facets.push([m, q, r]);
                split.push(true);
            }
            any = true;
        }
        any
    }

    /// Radius of the smallest sphere about the body origin holding the surface (m).
    pub fn reach(&self) -> f64 {
        self.vertices.iter().map(|v| v.length()).fold(0.0, f64::max)
    }
}

/// The first pair of non-adjacent segments of the closed polyline `p` (x–y) that cross.
fn first_crossing(p: &[DVec3]) -> Option<(usize, usize)> {
    let n = p.len();
    let cross =
        |o: DVec3, a: DVec3, b: DVec3| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let segment = |k: usize| (p[k], p[(k + 1) % n]);
    (0..n).find_map(|i| {
        let (a, b) = segment(i);
        (i + 2..n)
            .filter(|&j| (j + 1) % n != i)
            .find(|&j| {
                let (c, d) = segment(j);
                let (d1, d2) = (cross(a, b, c), cross(a, b, d));
                let (d3, d4) = (cross(c, d, a), cross(c, d, b));
                d1 * d2 < 0.0 && d3 * d4 < 0.0
            })
            .map(|j| (i, j))
    })
}

/// Where on a facet its closest point lies: a corner (0, 1, 2), an edge (from corner k to
/// corner k + 1) or the face itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Feature {
    Corner(u8),
    Edge(u8),
    Face,
}

/// The point of segment ab closest to p; in 2D a segment's "face" is its interior.
#[inline]
pub fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let t = (p - a).dot(ab) / ab.length_squared();
    if t <= 0.0 {
        (a, Feature::Corner(0))
    } else if t >= 1.0 {
        (b, Feature::Corner(1))
    } else {
        (a + ab * t, Feature::Face)
    }
}

/// The point of triangle abc closest to p (Ericson, Real-Time Collision Detection, 5.1.5): on
/// the face, an edge or a corner, whichever region p projects into.
#[inline]
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Corner(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Corner(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Corner(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (
            b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))),
            Feature::Edge(1),
        );
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Which facets meet at each vertex, and (3D) which facet lies across each edge of a facet.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Topology {
    vertex_start: Vec<u32>,
    vertex_facets: Vec<u32>,
    /// Per facet, the facet across its edge e (from corner e to corner e + 1); 2D: the
    /// segments before and after.
    across: Vec<[u32; 3]>,
}

impl Topology {
    pub fn of(surface: &ToolSurface) -> Self {
        let corners = surface.corner_count();
        let mut count = vec![0u32; surface.vertices.len() + 1];
        for f in &surface.facets {
            for &v in &f[..corners] {
                count[v as usize + 1] += 1;
            }
        }
        for v in 0..surface.vertices.len() {
            count[v + 1] += count[v];
        }
        let mut fill = count.clone();
        let mut vertex_facets = vec![0u32; count[surface.vertices.len()] as usize];
        for (k, f) in surface.facets.iter().enumerate() {
            for &v in &f[..corners] {
                vertex_facets[fill[v as usize] as usize] = k as u32;
                fill[v as usize] += 1;
            }
        }
        let mut t = Self {
            vertex_start: count,
            vertex_facets,
            across: Vec::new(),
        };
        let n = surface.facets.len() as u32;
        t.across = (0..surface.facets.len())
            .map(|k| match surface.dimension {
                Dimension::D2 => [(k as u32 + n - 1) % n, (k as u32 + 1) % n, u32::MAX],
                Dimension::D3 => {
                    let f = surface.facets[k];
                    [0, 1, 2].map(|e| {
                        let (a, b) = (f[e], f[(e + 1) % 3]);
                        t.facets_at(a as usize)
                            .iter()
                            .copied()
                            .find(|&g| g as usize != k && surface.facets[g as usize].contains(&b))
                            .unwrap_or(u32::MAX)
                    })
                }
            })
            .collect();
        t
    }

    /// The facets that have vertex `v` as a corner.
    pub fn facets_at(&self, v: usize) -> &[u32] {
        &self.vertex_facets[self.vertex_start[v] as usize..self.vertex_start[v + 1] as usize]
    }

    /// The facet across edge `e` of facet `k` (3D).
    pub fn across(&self, k: usize, e: usize) -> usize {
        self.across[k][e] as usize
    }
}

/// Whether the segment from `p` to `q` crosses facet `k` (3D: the triangle, Möller–Trumbore;
/// 2D: the segment).
pub fn path_crosses(surface: &ToolSurface, k: usize, p: DVec3, q: DVec3) -> bool {
    segment_crosses(surface.dimension, surface.corners(k), p, q)
}

/// Whether the segment from `p` to `q` crosses the facet with corners `[a, b, c]` (2D: the
/// segment ab).
pub fn segment_crosses(dimension: Dimension, [a, b, c]: [DVec3; 3], p: DVec3, q: DVec3) -> bool {
    let d = q - p;
    match dimension {
        Dimension::D3 => {
            let (e1, e2) = (b - a, c - a);
            let h = d.cross(e2);
            let det = e1.dot(h);
            // A segment (nearly) in the triangle's plane does not cross it.
            if det.abs() <= 1e-9 * e1.length() * e2.length() * d.length() {
                return false;
            }
            let s = p - a;
            let u = s.dot(h) / det;
            let qv = s.cross(e1);
            let v = d.dot(qv) / det;
            let t = e2.dot(qv) / det;
            (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&t)
        }
        Dimension::D2 => {
            let cross = |u: DVec3, v: DVec3| u.x * v.y - u.y * v.x;
            let e = b - a;
            let den = cross(d, e);
            if den.abs() <= 1e-9 * d.length() * e.length() {
                return false;
            }
            let t = cross(a - p, e) / den;
            let u = cross(a - p, d) / den;
            (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)
        }
    }
}

/// Angle-weighted pseudo-normals of a closed surface (Bærentzen and Aanæs 2005): with them the
/// sign of (p − closest point)·n tells inside from outside correctly at edges and corners too,
/// concave ones included.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PseudoNormals {
    /// Per facet: its own normal and the normals of its three edges.
    facets: Vec<[DVec3; 4]>,
    /// Per vertex.
    vertices: Vec<DVec3>,
}

impl PseudoNormals {
    pub fn of(surface: &ToolSurface) -> Self {
        let n = surface.facets.len();
        let normals: Vec<DVec3> = (0..n).map(|k| surface.facet_normal(k)).collect();
        let mut vertex = vec![DVec3::ZERO; surface.vertices.len()];
        let mut edge_sum = std::collections::HashMap::<(u32, u32), DVec3>::new();
        let corners = if surface.dimension == Dimension::D3 {
            3
        } else {
            2
        };
        for (k, f) in surface.facets.iter().enumerate() {
            let pts = surface.corners(k);
            for c in 0..corners {
                // The angle of the facet at this corner (π/2… for segments each end counts once).
                let angle = if corners == 3 {
                    (pts[(c + 1) % 3] - pts[c]).angle_between(pts[(c + 2) % 3] - pts[c])
                } else {
                    1.0
                };
                vertex[f[c] as usize] += normals[k] * angle;
            }
            if corners == 3 {
                for e in 0..3 {
                    let (a, b) = (f[e], f[(e + 1) % 3]);
                    *edge_sum.entry((a.min(b), a.max(b))).or_default() += normals[k];
                }
            }
        }
        let facets = surface
            .facets
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let edge = |e: usize| {
                    if corners == 3 {
                        let (a, b) = (f[e], f[(e + 1) % 3]);
                        edge_sum[&(a.min(b), a.max(b))].normalize_or(normals[k])
                    } else {
                        normals[k]
                    }
                };
                [normals[k], edge(0), edge(1), edge(2)]
            })
            .collect();
        Self {
            facets,
            vertices: vertex.into_iter().map(|v| v.normalize_or_zero()).collect(),
        }
    }

    /// Recomputes the normals of the facets in `changed` (their corners moved), of their edges
    /// and of their corners, from `surface` as it is now; every other normal is unchanged.
    pub fn refresh(&mut self, surface: &ToolSurface, topology: &Topology, changed: &[usize]) {
        for &k in changed {
            self.facets[k][0] = surface.facet_normal(k);
        }
        let corners = surface.corner_count();
        for &k in changed {
            if corners == 3 {
                for e in 0..3 {
                    let g = topology.across(k, e);
                    let normal =
                        (self.facets[k][0] + self.facets[g][0]).normalize_or(self.facets[k][0]);
                    self.facets[k][1 + e] = normal;
                    if let Some(eg) = (0..3).find(|&eg| topology.across(g, eg) == k) {
                        self.facets[g][1 + eg] = normal;
                    }
                }
            } else {
                let n = self.facets[k][0];
                self.facets[k] = [n; 4];
            }
        }
        for &k in changed {
            for &v in &surface.facets[k][..corners] {
                self.vertices[v as usize] = self.vertex_normal(surface, topology, v as usize);
            }
        }
    }

    /// The angle-weighted normal of vertex `v` from its facets' normals.
    fn vertex_normal(&self, surface: &ToolSurface, topology: &Topology, v: usize) -> DVec3 {
        let corners = surface.corner_count();
        topology
            .facets_at(v)
            .iter()
            .map(|&k| {
                let k = k as usize;
                let angle = if corners == 3 {
                    let f = surface.facets[k];
                    let c = (0..3).find(|&c| f[c] as usize == v).expect("a corner");
                    let pts = surface.corners(k);
                    (pts[(c + 1) % 3] - pts[c]).angle_between(pts[(c + 2) % 3] - pts[c])
                } else {
                    1.0
                };
                self.facets[k][0] * angle
            })
            .sum::<DVec3>()
            .normalize_or_zero()
    }

    /// The pseudo-normal at `feature` of facet `k`.
    pub fn at(&self, surface: &ToolSurface, k: usize, feature: Feature) -> DVec3 {
        match feature {
            Feature::Face => self.facets[k][0],
            Feature::Edge(e) => self.facets[k][1 + e as usize],
            Feature::Corner(c) => self.vertices[surface.facets[k][c as usize] as usize],
        }
    }
}

/// The closest surface point to a body-frame point, with the facet and feature it lies on.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfacePoint {
    pub point: DVec3,
    pub facet: usize,
    pub feature: Feature,
    pub distance: f64,
}

/// Facets sorted into cubic cells of the body frame: a facet is listed in every cell its
/// bounding box touches.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FacetGrid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    facets: Vec<u32>,
    /// The box each facet is listed over: its bounding box grown by [`LISTING_MARGIN`] cells, so
    /// that a facet moved a little (by wear) is still found without rebuilding the grid.
    listed: Vec<(DVec3, DVec3)>,
}

/// The most cells a facet grid holds.
const MAX_GRID_CELLS: f64 = 16.0 * 1024.0 * 1024.0;

/// How far beyond its bounding box a facet is listed, in cells.
const LISTING_MARGIN: f64 = 0.1;

impl FacetGrid {
    /// Cells of edge `cell` (m), a little larger than the largest particle diameter is a good
    /// choice.
    pub fn build(surface: &ToolSurface, cell: f64) -> Self {
        let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for &v in &surface.vertices {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        // A tool many thousand cells across gets coarser cells: the grid stays small, and only
        // the search slows.
        let cells_along = |cell: f64| ((hi - lo) / cell).floor() + 1.0;
        let mut cell = cell;
        while cells_along(cell).element_product() > MAX_GRID_CELLS {
            cell *= 2.0;
        }
        let dims = cells_along(cell).to_array().map(|n| n as usize);
        let mut grid = Self {
            origin: lo,
            cell,
            dims,
            start: Vec::new(),
            facets: Vec::new(),
            listed: Vec::new(),
        };
        let mut lists = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let margin = LISTING_MARGIN * cell;
        for k in 0..surface.facets.len() {
            let [a, b, c] = surface.corners(k);
            let (blo, bhi) = (a.min(b).min(c) - margin, a.max(b).max(c) + margin);
            grid.listed.push((blo, bhi));
            let (flo, fhi) = (grid.coords(blo), grid.coords(bhi));
            for z in flo[2]..=fhi[2] {
                for y in flo[1]..=fhi[1] {
                    for x in flo[0]..=fhi[0] {
                        lists[grid.index([x, y, z])].push(k as u32);
                    }
                }
            }
        }
        grid.start = std::iter::once(0)
            .chain(lists.iter().scan(0u32, |acc, l| {
                *acc += l.len() as u32;
                Some(*acc)
            }))
            .collect();
        grid.facets = lists.concat();
        grid
    }

    fn coords(&self, x: DVec3) -> [usize; 3] {
        crate::neighbours::cell_coords(x, self.origin, self.cell, self.dims)
    }

    /// The cell edge (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Whether facet `k` of `surface` (moved since the grid was built) still lies within the
    /// box it is listed over, so that the grid finds it.
    pub fn still_lists(&self, surface: &ToolSurface, k: usize) -> bool {
        let [a, b, c] = surface.corners(k);
        let (lo, hi) = self.listed[k];
        a.min(b).min(c).cmpge(lo).all() && a.max(b).max(c).cmple(hi).all()
    }

    /// The squared distance from `p` to the box facet `k` is listed over (0 inside it), a lower
    /// bound of its distance to the facet.
    fn box_distance_squared(&self, k: usize, p: DVec3) -> f64 {
        let (lo, hi) = self.listed[k];
        (lo - p).max(p - hi).max(DVec3::ZERO).length_squared()
    }

    /// The body-frame box the grid covers (min, max).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let size = DVec3::new(
            self.dims[0] as f64,
            self.dims[1] as f64,
            self.dims[2] as f64,
        ) * self.cell;
        (self.origin, self.origin + size)
    }

    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// The closest surface point to `p` within `reach` of it; when none is, `None` or a farther
    /// point (callers keep the points within reach). The cells are visited in rings around p's
    /// cell, facets beyond reach are passed over on their box, and the search stops as soon as
    /// no unvisited cell can hold a closer point.
    pub fn closest(&self, surface: &ToolSurface, p: DVec3, reach: f64) -> Option<SurfacePoint> {
        self.search(surface, p, reach, |_| true, None)
    }

    /// [`FacetGrid::closest`] starting from facet `hint` (a particle's facet of the step before):
    /// its point bounds the search from the start, so that most facets are passed over on their
    /// box. Whatever the hint, a point within `reach` is the same as without one.
    pub fn closest_from(
        &self,
        surface: &ToolSurface,
        p: DVec3,
        reach: f64,
        hint: Option<usize>,
    ) -> Option<SurfacePoint> {
        let start = hint
            .filter(|&k| k < surface.facets.len())
            .map(|k| closest_on_facet(surface, k, p));
        self.search(surface, p, reach, |_| true, start)
    }

    /// The facets listed in the cells within `reach` of `p` (each once, ascending).
    pub fn facets_near(&self, p: DVec3, reach: f64) -> Vec<usize> {
        let (lo, hi) = (self.coords(p - reach), self.coords(p + reach));
        let mut out = Vec::new();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = self.index([x, y, z]);
                    let listed = &self.facets[self.start[c] as usize..self.start[c + 1] as usize];
                    out.extend(listed.iter().map(|&k| k as usize));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// [`FacetGrid::closest`] among the facets `accept` lets through.
    pub fn closest_where(
        &self,
        surface: &ToolSurface,
        p: DVec3,
        reach: f64,
        accept: impl Fn(usize) -> bool,
    ) -> Option<SurfacePoint> {
        self.search(surface, p, reach, accept, None)
    }

    /// The ring search behind [`FacetGrid::closest`], from the best point `start` if any.
    fn search(
        &self,
        surface: &ToolSurface,
        p: DVec3,
        reach: f64,
        accept: impl Fn(usize) -> bool,
        start: Option<SurfacePoint>,
    ) -> Option<SurfacePoint> {
        // Far outside the grid's box nothing is near.
        for k in 0..3 {
            let below = p[k] + reach < self.origin[k];
            let above = p[k] - reach > self.origin[k] + self.cell * self.dims[k] as f64;
            if below || above {
                return None;
            }
        }
        let (lo, hi) = (self.coords(p - reach), self.coords(p + reach));
        let centre = self.coords(p.clamp(
            self.origin,
            self.origin
                + self.cell
                    * DVec3::new(
                        self.dims[0] as f64,
                        self.dims[1] as f64,
                        self.dims[2] as f64,
                    ),
        ));
        let rings = (0..3)
            .map(|k| (centre[k] - lo[k]).max(hi[k] - centre[k]))
            .max()
            .unwrap_or(0);
        let mut best = start;
        for ring in 0..=rings {
            self.for_each_cell_in_ring(centre, ring, lo, hi, |c| {
                for &k in &self.facets[self.start[c] as usize..self.start[c + 1] as usize] {
                    let k = k as usize;
                    // A facet whose listed box lies farther than the best point so far, or
                    // than reach, cannot hold a nearer point within reach.
                    let bound = best.map_or(reach, |b| b.distance.min(reach));
                    let beaten = self.box_distance_squared(k, p) > bound * bound;
                    if beaten || !accept(k) {
                        continue;
                    }
                    let hit = closest_on_facet(surface, k, p);
                    // Of equally near facets (an edge or a corner they share) the first in the
                    // surface's order, whatever order the cells are visited in.
                    let nearer = |b: SurfacePoint| {
                        hit.distance < b.distance
                            || (hit.distance == b.distance && hit.facet < b.facet)
                    };
                    if best.is_none_or(nearer) {
                        best = Some(hit);
                    }
                }
            });
            // Every unvisited cell within reach lies beyond the box of the rings visited so
            // far (on the sides where the box has not yet reached the end of the search).
            let cleared = (0..3)
                .map(|k| {
                    let below = if centre[k] <= lo[k] + ring {
                        f64::INFINITY
                    } else {
                        p[k] - (self.origin[k] + (centre[k] - ring) as f64 * self.cell)
                    };
                    let above = if centre[k] + ring >= hi[k] {
                        f64::INFINITY
                    } else {
                        self.origin[k] + (centre[k] + ring + 1) as f64 * self.cell - p[k]
                    };
                    below.min(above)
                })
                .fold(f64::INFINITY, f64::min);
            if best.is_some_and(|b| b.distance <= cleared) {
                break;
            }
        }
        best
    }

    /// Calls `f` with each cell at Chebyshev distance `ring` from `centre` inside [lo, hi].
    fn for_each_cell_in_ring(
        &self,
        centre: [usize; 3],
        ring: usize,
        lo: [usize; 3],
        hi: [usize; 3],
        mut f: impl FnMut(usize),
    ) {
        let span = |k: usize| {
            let a = centre[k].saturating_sub(ring).max(lo[k]);
            let b = (centre[k] + ring).min(hi[k]);
            a..=b
        };
        for z in span(2) {
            for y in span(1) {
                for x in span(0) {
                    let c = [x, y, z];
                    let on_ring = (0..3).any(|k| c[k].abs_diff(centre[k]) == ring);
                    if ring == 0 || on_ring {
                        f(self.index(c));
                    }
                }
            }
        }
    }
}

/// The point of facet `k` closest to `p`.
#[inline]
fn closest_on_facet(surface: &ToolSurface, k: usize, p: DVec3) -> SurfacePoint {
    let [a, b, c] = surface.corners(k);
    let (point, feature) = match surface.dimension {
        Dimension::D3 => closest_on_triangle(p, a, b, c),
        Dimension::D2 => closest_on_segment(p, a, b),
    };
    SurfacePoint {
        point,
        facet: k,
        feature,
        distance: p.distance(point),
    }
}

/// Whether the segment from `a` to `b` touches `zone`: an end or its midpoint lies in it.
fn edge_touches(zone: &dyn Fn(DVec3) -> bool, a: DVec3, b: DVec3) -> bool {
    zone(a) || zone(b) || zone(0.5 * (a + b))
}

/// The share of the points of a barycentric lattice over the triangle `corners` (its corners,
/// edges and inside, 8 divisions a side) that lie in `zone`.
fn share_in_zone([a, b, c]: [DVec3; 3], zone: &dyn Fn(DVec3) -> bool) -> f64 {
    const DIVISIONS: usize = 8;
    let (mut inside, mut all) = (0, 0);
    for i in 0..=DIVISIONS {
        for j in 0..=DIVISIONS - i {
            let (u, v) = (i as f64 / DIVISIONS as f64, j as f64 / DIVISIONS as f64);
            all += 1;
            inside += usize::from(zone(a + (b - a) * u + (c - a) * v));
        }
    }
    inside as f64 / all as f64
}
