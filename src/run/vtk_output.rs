//! ParaView output (`run --vtk N`): every N steps the particles as VTU and the broken bonds and
//! each tool's surface as VTP in `vtk/`, and `run.pvd`, the time series ParaView opens.
//!
//! Particles carry radius, velocity, damage (the share of their initial bonds broken), fragment
//! (their bonded cluster), detached (1 for rock that has left the block), material and the
//! fields each physics adds (heat: temperature). Tool surfaces are in world coordinates, with
//! the fields each physics adds at their vertices (wear: the depth; heat: the temperature of
//! the nearest thermal node). The files are written with vtkio; `run.pvd` is a short XML index
//! written here.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, PolyDataPiece,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

use rockcut_systems::bonds::Bonds;
use rockcut_systems::fragments::Clusters;
use rockcut_systems::params::Dimension;
use rockcut_systems::tools::{Tool, ToolFacets, ToolOrder};
use rockcut_systems::Simulation;

use crate::error::{io_error, AppError};
use crate::files::write_atomic;
use crate::physics::AppPhysics;

/// The folder of the VTK frames inside a run folder.
pub const VTK_FOLDER: &str = "vtk";
/// The time series' index in the run folder.
pub const PVD_NAME: &str = "run.pvd";

/// One frame of the series: its step, time and files (relative to the run folder).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VtkFrame {
    pub step: u64,
    pub time: f64,
    pub files: Vec<String>,
}

/// The frames written so far, and where and how often to write them.
pub struct VtkSeries {
    out: PathBuf,
    every: u64,
    pub frames: Vec<VtkFrame>,
}

impl VtkSeries {
    /// A series in `out`, every `every` steps, continuing the `earlier` frames of a resumed run.
    pub fn open(out: &Path, every: u64, earlier: Vec<VtkFrame>) -> Result<Self, AppError> {
        let folder = out.join(VTK_FOLDER);
        std::fs::create_dir_all(&folder).map_err(|e| io_error(&folder, "create", e))?;
        Ok(Self {
            out: out.to_owned(),
            every: every.max(1),
            frames: earlier,
        })
    }

    /// Writes the frame of the state now, with the fields of `physics`, if its step is due and
    /// not yet written, and the index.
    pub fn write_frame_if_due(
        &mut self,
        sim: &Simulation,
        initial: &Clusters,
        physics: &[&dyn AppPhysics],
    ) -> Result<(), AppError> {
        let clock = sim.clock();
        let written = self.frames.last().is_some_and(|f| f.step >= clock.step);
        if !clock.step.is_multiple_of(self.every) || written {
            return Ok(());
        }
        let mut files = vec![(
            format!("{VTK_FOLDER}/particles_{:08}.vtu", clock.step),
            particles_vtk(sim, initial, physics),
        )];
        files.push((
            format!("{VTK_FOLDER}/broken_bonds_{:08}.vtp", clock.step),
            broken_bonds_vtk(sim),
        ));
        for (name, vtk) in tool_surfaces_vtk(sim, physics) {
            files.push((
                format!("{VTK_FOLDER}/tool_{name}_{:08}.vtp", clock.step),
                vtk,
            ));
        }
        for (name, vtk) in &files {
            let path = self.out.join(name);
            let mut bytes = Vec::new();
            vtk.clone()
                .write_xml(&mut bytes)
                .map_err(|e| AppError(format!("{}: cannot encode: {e}", path.display())))?;
            write_atomic(&path, &bytes).map_err(|e| io_error(&path, "write", e))?;
        }
        self.frames.push(VtkFrame {
            step: clock.step,
            time: clock.time,
            files: files.into_iter().map(|(name, _)| name).collect(),
        });
        let path = self.out.join(PVD_NAME);
        write_atomic(&path, pvd_text(&self.frames).as_bytes())
            .map_err(|e| io_error(&path, "write", e))
    }
}

/// The `.pvd` collection: one data set per file of each frame, parts told apart by `part`.
fn pvd_text(frames: &[VtkFrame]) -> String {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for frame in frames {
        for (part, file) in frame.files.iter().enumerate() {
            text.push_str(&format!(
                "    <DataSet timestep=\"{:.9e}\" part=\"{part}\" file=\"{file}\"/>\n",
                frame.time
            ));
        }
    }
    text.push_str("  </Collection>\n</VTKFile>\n");
    text
}

fn vtk(title: &str, data: DataSet) -> Vtk {
    Vtk {
        version: Version::Auto,
        title: title.to_owned(),
        byte_order: ByteOrder::LittleEndian,
        data,
        file_path: None,
    }
}

fn scalars(name: &str, values: Vec<f64>) -> Attribute {
    Attribute::scalars(name, 1).with_data(values)
}

fn flat(points: impl Iterator<Item = glam::DVec3>) -> Vec<f64> {
    points.flat_map(|p| p.to_array()).collect()
}

/// The share of each particle's bonds at the start that are broken now.
fn damage(n: usize, bonds: &Bonds) -> Vec<f64> {
    let mut total = vec![0.0; n];
    let mut broken = vec![0.0; n];
    for b in &bonds.list {
        for i in [b.i as usize, b.j as usize] {
            total[i] += 1.0;
            if !b.intact {
                broken[i] += 1.0;
            }
        }
    }
    broken
        .iter()
        .zip(&total)
        .map(|(b, t)| if *t > 0.0 { b / t } else { 0.0 })
        .collect()
}

fn particles_vtk(sim: &Simulation, initial: &Clusters, physics: &[&dyn AppPhysics]) -> Vtk {
    let p = sim.particles();
    let n = p.len();
    let clusters = Clusters::of(n, sim.bonds());
    let detached = clusters.detached_since(initial);
    let mut point = vec![
        scalars("radius", p.radius.clone()),
        Attribute::vectors("velocity").with_data(flat(p.velocity.iter().copied())),
        Attribute::vectors("angular_velocity").with_data(flat(p.angular_velocity.iter().copied())),
        scalars("damage", damage(n, sim.bonds())),
        Attribute::scalars("fragment", 1).with_data(clusters.label.clone()),
        Attribute::scalars("detached", 1)
            .with_data(detached.iter().map(|&d| u8::from(d)).collect::<Vec<u8>>()),
        Attribute::scalars("material", 1).with_data(
            p.material
                .iter()
                .map(|&m| u32::from(m))
                .collect::<Vec<u32>>(),
        ),
    ];
    for physics in physics {
        for (name, values) in physics.vtk_particle_fields(sim) {
            point.push(scalars(name, values));
        }
    }
    vtk(
        "rockcut particles",
        DataSet::inline(point_cloud(&p.position, point)),
    )
}

/// Points as vertex cells carrying the attributes `point`.
fn point_cloud(points: &[glam::DVec3], point: Vec<Attribute>) -> UnstructuredGridPiece {
    let n = points.len();
    UnstructuredGridPiece {
        points: flat(points.iter().copied()).into(),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            },
            types: vec![CellType::Vertex; n],
        },
        data: Attributes {
            point,
            cell: Vec::new(),
        },
    }
}

/// Points (vertex cells) with one scalar per point, as VTU bytes: a tool's thermal nodes in
/// world coordinates with their temperatures (the thermal horizon's end field).
pub fn point_field_vtu(
    points: &[glam::DVec3],
    name: &str,
    values: Vec<f64>,
) -> Result<Vec<u8>, AppError> {
    let piece = point_cloud(points, vec![scalars(name, values)]);
    let mut bytes = Vec::new();
    vtk("rockcut tool field", DataSet::inline(piece))
        .write_xml(&mut bytes)
        .map_err(|e| AppError(format!("cannot encode the {name} field: {e}")))?;
    Ok(bytes)
}

fn broken_bonds_vtk(sim: &Simulation) -> Vtk {
    let p = sim.particles();
    let broken: Vec<_> = sim.bonds().list.iter().filter(|b| !b.intact).collect();
    let points = broken
        .iter()
        .flat_map(|b| [p.position[b.i as usize], p.position[b.j as usize]]);
    let piece = PolyDataPiece {
        points: flat(points).into(),
        lines: Some(VertexNumbers::XML {
            connectivity: (0..2 * broken.len() as u64).collect(),
            offsets: (1..=broken.len() as u64).map(|k| 2 * k).collect(),
        }),
        ..Default::default()
    };
    vtk("rockcut broken bonds", DataSet::inline(piece))
}

/// Each tool's surface now, by tool name.
fn tool_surfaces_vtk(sim: &Simulation, physics: &[&dyn AppPhysics]) -> Vec<(String, Vtk)> {
    let dim = *sim.world.resource::<Dimension>();
    sim.world
        .resource::<ToolOrder>()
        .0
        .iter()
        .map(|&e| {
            let entity = sim.world.entity(e);
            let tool = entity.get::<Tool>().expect("tool");
            let facets = entity.get::<ToolFacets>().expect("tool facets");
            let surface = &facets.surface;
            let point = physics
                .iter()
                .flat_map(|physics| physics.vtk_tool_fields(entity, surface))
                .map(|(name, values)| scalars(name, values))
                .collect();
            let corners = |k: usize| if dim == Dimension::D2 { 2 } else { 3 } * k as u64;
            let topology = VertexNumbers::XML {
                connectivity: surface
                    .facets
                    .iter()
                    .flat_map(|f| f[..corners(1) as usize].to_vec())
                    .map(u64::from)
                    .collect(),
                offsets: (1..=surface.facets.len()).map(corners).collect(),
            };
            let (lines, polys) = match dim {
                Dimension::D2 => (Some(topology), None),
                Dimension::D3 => (None, Some(topology)),
            };
            let piece = PolyDataPiece {
                points: flat(surface.vertices.iter().map(|&v| tool.to_world(v))).into(),
                lines,
                polys,
                data: Attributes {
                    point,
                    cell: Vec::new(),
                },
                ..Default::default()
            };
            (
                tool.name.clone(),
                vtk("rockcut tool", DataSet::inline(piece)),
            )
        })
        .collect()
}
