//! `packing: File(path: "…")`: a specimen's particles read from a CSV another code (or an earlier
//! run's `particles_end.csv`) made, so that its packing can be bonded and compared.
//!
//! The file has a header naming its columns: x, y, z (3D; optional in 2D) and r, in metres;
//! `x_m`, `y_m`, `z_m` and `radius`/`radius_m` are read as well, other columns are ignored.

use std::path::Path;

use glam::DVec3;
use serde::Deserialize;

use rockcut_systems::packing::{PackingKind, Region};
use rockcut_systems::params::Dimension;

/// A specimen's particles: packed by rockcut, or read from a file.
#[derive(Clone, Debug, Deserialize)]
#[serde(try_from = "RawSpecimenPacking")]
pub enum SpecimenPacking {
    Packed(PackingKind),
    /// The file (relative to the scene's folder) and, once the scene is read, its particles.
    File {
        path: String,
        particles: Vec<(DVec3, f64)>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
enum RawSpecimenPacking {
    Random {
        r_min: crate::scene::Positive,
        r_max: crate::scene::Positive,
        #[serde(default)]
        seed: u64,
        #[serde(default)]
        solid_fraction: Option<crate::scene::Fraction>,
    },
    Regular {
        radius: crate::scene::Positive,
    },
    File {
        path: String,
    },
}

impl TryFrom<RawSpecimenPacking> for SpecimenPacking {
    type Error = String;
    fn try_from(raw: RawSpecimenPacking) -> Result<Self, String> {
        let kind = match raw {
            RawSpecimenPacking::File { path } => {
                return Ok(SpecimenPacking::File {
                    path,
                    particles: Vec::new(),
                })
            }
            RawSpecimenPacking::Random {
                r_min,
                r_max,
                seed,
                solid_fraction,
            } => crate::scene::PackingSpec::random(r_min, r_max, seed, solid_fraction)?,
            RawSpecimenPacking::Regular { radius } => PackingKind::Regular { radius: radius.0 },
        };
        Ok(SpecimenPacking::Packed(kind))
    }
}

impl SpecimenPacking {
    /// (r_min, r_max) of the particles (m).
    pub fn radius_range(&self) -> (f64, f64) {
        match self {
            SpecimenPacking::Packed(kind) => crate::scene::material_file::radius_range(kind),
            SpecimenPacking::File { particles, .. } => particles
                .iter()
                .fold((f64::INFINITY, 0.0), |(a, b), &(_, r)| (a.min(r), b.max(r))),
        }
    }
}

/// The particles of the CSV at `path` for a specimen filling `region`: every row finite, radii
/// positive, centres inside the region's box, at most `limit` rows.
pub fn read_particles(
    path: &Path,
    dim: Dimension,
    region: &Region,
    limit: u64,
) -> Result<Vec<(DVec3, f64)>, String> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|e| format!("cannot read the packing file {}: {e}", path.display()))?;
    let headers = reader
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let columns = Columns::of(&headers, dim).map_err(|e| format!("{}: {e}", path.display()))?;
    let bounds = region.bounds();
    let mut particles = Vec::new();
    for (k, row) in reader.records().enumerate() {
        let line = k + 2;
        let at_line = |e: String| format!("{}: line {line}: {e}", path.display());
        let row = row.map_err(|e| at_line(e.to_string()))?;
        let particle = columns.particle(&row, dim, bounds).map_err(at_line)?;
        if particles.len() as u64 >= limit {
            return Err(format!(
                "{}: more than {limit} particles; set ROCKCUT_MAX_PARTICLES to allow more",
                path.display()
            ));
        }
        particles.push(particle);
    }
    if particles.is_empty() {
        return Err(format!(
            "{}: no particle in the packing file",
            path.display()
        ));
    }
    Ok(particles)
}

/// Where a packing file's x, y, z (3D) and r are among its columns.
struct Columns {
    x: usize,
    y: usize,
    z: Option<usize>,
    r: usize,
}

impl Columns {
    fn of(headers: &csv::StringRecord, dim: Dimension) -> Result<Self, String> {
        let needed = |names: &[&str]| {
            headers
                .iter()
                .position(|h| names.contains(&h))
                .ok_or_else(|| {
                    format!(
                        "no column {} in its header ({}); name the columns x, y, z and r (m)",
                        names[0],
                        headers.iter().collect::<Vec<_>>().join(", ")
                    )
                })
        };
        Ok(Self {
            x: needed(&["x", "x_m"])?,
            y: needed(&["y", "y_m"])?,
            z: match dim {
                Dimension::D3 => Some(needed(&["z", "z_m"])?),
                Dimension::D2 => None,
            },
            r: needed(&["r", "radius", "radius_m"])?,
        })
    }

    /// The particle of `row`: its centre, inside the box `(lo, hi)`, and its positive radius.
    fn particle(
        &self,
        row: &csv::StringRecord,
        dim: Dimension,
        (lo, hi): (DVec3, DVec3),
    ) -> Result<(DVec3, f64), String> {
        let value = |c: usize| -> Result<f64, String> {
            let text = row.get(c).unwrap_or("");
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("\"{text}\" is not a finite number"))
        };
        let centre = DVec3::new(
            value(self.x)?,
            value(self.y)?,
            self.z.map(value).transpose()?.unwrap_or(0.0),
        );
        let radius = value(self.r)?;
        if radius <= 0.0 {
            return Err(format!("radius {radius} must be > 0"));
        }
        let outside = match dim {
            Dimension::D2 => {
                centre.truncate().cmplt(lo.truncate()).any()
                    || centre.truncate().cmpgt(hi.truncate()).any()
            }
            Dimension::D3 => centre.cmplt(lo).any() || centre.cmpgt(hi).any(),
        };
        if outside {
            return Err(format!(
                "the centre {centre} lies outside the specimen's shape ({lo} to {hi}); \
                 give the shape that holds the packing"
            ));
        }
        Ok((centre, radius))
    }
}
