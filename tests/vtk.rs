//! ParaView export: the VTU and VTP frames of a run read back with vtkio hold the particles,
//! broken bonds and tool surfaces of the run, and run.pvd lists them in time order.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::run::{run_scene, RunOptions};
use rockcut::scene::SceneFile;
use vtkio::model::{Attribute, DataSet, IOBuffer, Piece, Vtk};

fn piece_data(path: &Path) -> DataSet {
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    vtk.data
}

fn array<'a>(attributes: &'a [Attribute], name: &str) -> &'a IOBuffer {
    attributes
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => Some(&d.data),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no point array {name}"))
}

fn f64s(buffer: &IOBuffer) -> Vec<f64> {
    match buffer {
        IOBuffer::F64(v) => v.clone(),
        other => panic!("expected f64 data, found {other:?}"),
    }
}

/// Runs `scene` for `steps` with its pick at 10 m/s (the scenes cut at 1–2 m/s; at 10 m/s a few
/// thousand steps already break bonds), a VTK frame every `every` steps.
fn export(scene: &str, steps: u64, every: u64) -> (tempfile::TempDir, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let fast = "tools.pick.motion.velocity=(10.0, 0.0, 0.0)"
        .parse()
        .unwrap();
    let file = SceneFile::load_with(Path::new(scene), &[fast]).unwrap();
    let opts = RunOptions {
        out: dir.path().to_owned(),
        steps: Some(steps),
        vtk_every: Some(every),
        ..RunOptions::default()
    };
    run_scene(&file, &opts, &AtomicBool::new(false)).unwrap();
    let summary = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
    (dir, serde_json::from_str(&summary).unwrap())
}

#[test]
fn a_2d_cut_exports_particles_bonds_and_the_worn_hot_tool() {
    let (dir, summary) = export("scenes/pick_cut_2d.ron", 8_000, 4_000);
    let vtk = dir.path().join("vtk");
    let DataSet::UnstructuredGrid { pieces, .. } = piece_data(&vtk.join("particles_00008000.vtu"))
    else {
        panic!("particles are an unstructured grid")
    };
    let Piece::Inline(particles) = &pieces[0] else {
        panic!("inline piece")
    };
    let n = summary["particles"].as_u64().unwrap() as usize;
    assert_eq!(particles.num_points(), n);
    let point = &particles.data.point;
    let radius = f64s(array(point, "radius"));
    assert!(radius.iter().all(|&r| (1e-4..1e-2).contains(&r)));
    assert_eq!(f64s(array(point, "velocity")).len(), 3 * n);
    let damage = f64s(array(point, "damage"));
    assert!(damage.iter().all(|d| (0.0..=1.0).contains(d)));
    assert!(
        damage.iter().any(|&d| d > 0.0),
        "the cut has damaged the rock"
    );
    let temperature = f64s(array(point, "temperature"));
    assert!(temperature.iter().all(|t| t.is_finite()));
    for name in ["fragment", "detached", "material", "angular_velocity"] {
        array(point, name);
    }

    let DataSet::PolyData { pieces, .. } = piece_data(&vtk.join("broken_bonds_00008000.vtp"))
    else {
        panic!("broken bonds are poly data")
    };
    let Piece::Inline(bonds) = &pieces[0] else {
        panic!("inline piece")
    };
    let broken = summary["bonds_broken"].as_u64().unwrap() as usize;
    assert!(broken > 0);
    assert_eq!(bonds.num_points(), 2 * broken, "two ends per broken bond");

    let DataSet::PolyData { pieces, .. } = piece_data(&vtk.join("tool_pick_00008000.vtp")) else {
        panic!("the tool is poly data")
    };
    let Piece::Inline(tool) = &pieces[0] else {
        panic!("inline piece")
    };
    assert!(
        tool.lines.is_some() && tool.polys.is_none(),
        "a 2D tool is a polyline"
    );
    let depth = f64s(array(&tool.data.point, "wear_depth"));
    assert_eq!(depth.len(), tool.num_points());
    let tool_t = f64s(array(&tool.data.point, "temperature"));
    assert!(tool_t.iter().all(|t| t.is_finite() && *t >= 19.0));

    let pvd = std::fs::read_to_string(dir.path().join("run.pvd")).unwrap();
    let frames: Vec<&str> = pvd.lines().filter(|l| l.contains("particles_")).collect();
    assert_eq!(frames.len(), 3, "steps 0, 4000 and 8000:\n{pvd}");
    assert!(frames[2].contains("particles_00008000.vtu"));
}

#[test]
fn a_3d_tool_exports_as_triangles() {
    let (dir, _) = export("scenes/pick_cut_3d.ron", 10, 10);
    let DataSet::PolyData { pieces, .. } =
        piece_data(&dir.path().join("vtk/tool_pick_00000010.vtp"))
    else {
        panic!("the tool is poly data")
    };
    let Piece::Inline(tool) = &pieces[0] else {
        panic!("inline piece")
    };
    let polys = tool.polys.as_ref().expect("a 3D tool has triangles");
    assert!(polys.num_cells() > 50);
    assert_eq!(polys.num_verts(), 3 * polys.num_cells());
}
