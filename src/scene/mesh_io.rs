//! Tool meshes on disk: STL (binary and ASCII) and Wavefront OBJ, read into checked closed
//! surfaces and written from generated ones.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use rockcut_systems::tool_geometry::ToolSurface;

/// Reads a closed triangle mesh, scaling its coordinates by `scale`. Errors name the file, the
/// place and the fix.
pub fn load(path: &Path, scale: f64) -> Result<ToolSurface, String> {
    let bytes = std::fs::read(path)
        .map_err(|e| format!("{}: cannot read the mesh: {e}", path.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let (vertices, triangles) = match ext.as_str() {
        "stl" => read_stl(&bytes),
        "obj" => read_obj(&bytes),
        _ => Err("unknown mesh format; use an .stl (binary or ASCII) or .obj file".to_owned()),
    }
    .map_err(|e| format!("{}: {e}", path.display()))?;
    if let Some(k) = vertices.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "{}: vertex {} is {}, not a finite point; correct or remove it",
            path.display(),
            k + 1,
            vertices[k]
        ));
    }
    let vertices = vertices.into_iter().map(|v| v * scale).collect();
    ToolSurface::mesh(vertices, triangles).map_err(|e| format!("{}: {e}", path.display()))
}

/// Merges bit-identical corners, as STL stores every triangle's corners separately.
fn weld(corners: Vec<[DVec3; 3]>) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut index = HashMap::new();
    let mut vertices = Vec::new();
    let triangles = corners
        .into_iter()
        .map(|t| {
            t.map(|v| {
                // + 0.0 turns −0.0 into 0.0, so both weld.
                let key = v.to_array().map(|c| (c + 0.0).to_bits());
                *index.entry(key).or_insert_with(|| {
                    vertices.push(v);
                    (vertices.len() - 1) as u32
                })
            })
        })
        .collect();
    (vertices, triangles)
}

/// Reads a binary or ASCII STL with `stl_io`. A file of 84 + 50·n bytes is binary whatever its
/// header says: many exporters start a binary header with `solid `, which `stl_io` takes for
/// ASCII, so such a header is blanked first (a binary STL's header carries nothing).
fn read_stl(bytes: &[u8]) -> Result<(Vec<DVec3>, Vec<[u32; 3]>), String> {
    let binary = bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        bytes.len() == 84 + 50 * n
    };
    let blanked;
    let bytes = if binary && bytes.starts_with(b"solid ") {
        blanked = [&[0u8; 80], &bytes[80..]].concat();
        &blanked
    } else {
        bytes
    };
    let mut cursor = std::io::Cursor::new(bytes);
    let triangles = stl_io::create_stl_reader(&mut cursor)
        .and_then(|reader| reader.collect::<std::io::Result<Vec<_>>>())
        .map_err(|e| {
            format!(
            "not a readable STL file ({e}): an ASCII STL starts with `solid `, a binary one has \
             84 + 50·n bytes"
        )
        })?;
    if triangles.is_empty() {
        return Err("the STL file holds no triangle".into());
    }
    let corners = triangles
        .iter()
        .map(|t| {
            t.vertices
                .map(|v| DVec3::from(<[f32; 3]>::from(v).map(f64::from)))
        })
        .collect();
    Ok(weld(corners))
}

fn read_obj(bytes: &[u8]) -> Result<(Vec<DVec3>, Vec<[u32; 3]>), String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "an OBJ file must be text".to_owned())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (no, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let xyz: Result<Vec<f64>, _> = words.take(3).map(str::parse).collect();
                match xyz {
                    Ok(v) if v.len() == 3 => vertices.push(DVec3::new(v[0], v[1], v[2])),
                    _ => {
                        return Err(format!(
                            "line {}: `v` needs three numbers, got `{}`",
                            no + 1,
                            line.trim()
                        ))
                    }
                }
            }
            Some("f") => {
                // `f a b c ...`, each corner `v`, `v/vt`, `v//vn` or `v/vt/vn`; 1-based or negative.
                let corners: Result<Vec<u32>, String> =
                    words
                        .map(|w| {
                            let v: i64 =
                                w.split('/').next().unwrap_or("").parse().map_err(|_| {
                                    format!("line {}: bad face corner `{w}`", no + 1)
                                })?;
                            let k = if v < 0 {
                                vertices.len() as i64 + v
                            } else {
                                v - 1
                            };
                            if k < 0 || k >= vertices.len() as i64 {
                                return Err(format!(
                                    "line {}: face corner {v} refers to no vertex",
                                    no + 1
                                ));
                            }
                            Ok(k as u32)
                        })
                        .collect();
                let corners = corners?;
                if corners.len() < 3 {
                    return Err(format!(
                        "line {}: a face needs at least three corners",
                        no + 1
                    ));
                }
                for k in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return Err("the OBJ file holds no face".into());
    }
    Ok((vertices, triangles))
}

/// A binary STL of `surface` (single precision, as the format has it), written by `stl_io`, with
/// `header` (its first 80 bytes: a name and the units) in the header `stl_io` leaves blank.
pub fn stl_bytes(surface: &ToolSurface, header: &str) -> Vec<u8> {
    let single = |v: DVec3| stl_io::Vector::new(v.to_array().map(|c| c as f32));
    let triangles: Vec<stl_io::Triangle> = (0..surface.facets.len())
        .map(|k| stl_io::Triangle {
            normal: single(surface.facet_normal(k)),
            vertices: surface.corners(k).map(single),
        })
        .collect();
    let mut out = Vec::new();
    stl_io::write_stl(&mut out, triangles.iter()).expect("writing to memory");
    let header = &header.as_bytes()[..header.len().min(80)];
    out[..header.len()].copy_from_slice(header);
    out
}

/// A Wavefront OBJ of `surface`.
pub fn obj_text(surface: &ToolSurface, comment: &str) -> String {
    let mut s = format!("# {comment}\n");
    for v in &surface.vertices {
        s.push_str(&format!("v {:.9e} {:.9e} {:.9e}\n", v.x, v.y, v.z));
    }
    for f in &surface.facets {
        s.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    s
}
