//! What the physics add to the Rerun recording of a run. Heat, with `color_by: Temperature`:
//! particles and tools coloured by temperature on one scale, the tools' thermal nodes (2D) and
//! mesh vertex colours (3D) on every frame, each tool's peak temperature as a time series; and a
//! scene that asks for Temperature without a heat section is refused. Wear: the wear map and the
//! deepest wear on every frame, and a 3D tool's mesh logged anew after each reshape. Supports:
//! their held particles from the first frame on.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use re_log_encoding::Decoder;
use rerun::external::arrow::array::{Array, AsArray};
use rerun::external::arrow::datatypes::{Float64Type, UInt32Type};
use rerun::log::{Chunk, LogMsg};
use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions, RunSummary};
use rockcut::scene::SceneFile;

/// One logged row of a component: its `step` (None when static) and its values as numbers
/// (scalars as f64, colours as their packed RGBA u32, other components only by their count).
#[derive(Clone, Debug)]
struct Row {
    step: Option<i64>,
    len: usize,
    numbers: Vec<f64>,
}

/// Every row of the recording, by entity and component name (`Mesh3D:vertex_colors`), in step
/// order.
fn read_rows(path: &Path) -> BTreeMap<(String, String), Vec<Row>> {
    let file = std::fs::File::open(path).expect("recording exists");
    let mut rows: BTreeMap<(String, String), Vec<Row>> = BTreeMap::new();
    for msg in Decoder::<LogMsg>::decode_lazy(std::io::BufReader::new(file)) {
        let LogMsg::ArrowMsg(_, arrow) = msg.expect("readable message") else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).expect("readable chunk");
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_owned();
        let steps: Option<Vec<i64>> = chunk
            .timelines()
            .iter()
            .find(|(name, _)| name.as_str() == "step")
            .map(|(_, column)| column.times_raw().to_vec());
        for column in chunk.components().0.values() {
            let list = &column.list_array;
            for r in 0..list.len() {
                if list.is_null(r) {
                    continue;
                }
                let values = list.value(r);
                let numbers = if let Some(a) = values.as_primitive_opt::<Float64Type>() {
                    a.values().iter().copied().collect()
                } else if let Some(a) = values.as_primitive_opt::<UInt32Type>() {
                    a.values().iter().map(|&c| c as f64).collect()
                } else {
                    Vec::new()
                };
                rows.entry((entity.clone(), column.descriptor.component.to_string()))
                    .or_default()
                    .push(Row {
                        step: steps.as_ref().map(|s| s[r]),
                        len: values.len(),
                        numbers,
                    });
            }
        }
    }
    for list in rows.values_mut() {
        list.sort_by_key(|r| r.step);
    }
    rows
}

fn run(scene: &str, steps: Option<u64>, out: &Path) -> RunSummary {
    run_file(
        &SceneFile::load(Path::new(scene)).expect("scene loads"),
        steps,
        out,
    )
}

fn run_file(file: &SceneFile, steps: Option<u64>, out: &Path) -> RunSummary {
    let opts = RunOptions {
        out: out.to_owned(),
        steps,
        rerun: RerunMode::Save,
        progress: false,
        ..RunOptions::default()
    };
    run_scene(file, &opts, &AtomicBool::new(false)).expect("run succeeds")
}

fn get<'a>(
    rows: &'a BTreeMap<(String, String), Vec<Row>>,
    entity: &str,
    component: &str,
) -> &'a [Row] {
    rows.get(&(entity.to_owned(), component.to_owned()))
        .unwrap_or_else(|| {
            panic!(
                "no {component} at {entity}; logged: {:?}",
                rows.keys().collect::<Vec<_>>()
            )
        })
}

/// The number of different colours in a row.
fn distinct(row: &Row) -> usize {
    let mut c: Vec<u64> = row.numbers.iter().map(|&x| x as u64).collect();
    c.sort_unstable();
    c.dedup();
    c.len()
}

/// Temporal rows only, one per frame.
fn frames(rows: &[Row]) -> Vec<&Row> {
    rows.iter().filter(|r| r.step.is_some()).collect()
}

/// Rows at step 0 and every `interval` steps to `steps`.
fn expected_frames(steps: u64, interval: u64) -> usize {
    (steps / interval + 1) as usize
}

#[test]
fn a_heated_2d_cut_records_rock_and_tool_temperatures() {
    let out = tempfile::tempdir().unwrap();
    let summary = run("tests/scenes/small_pick_heat_2d.ron", None, out.path());
    let rows = read_rows(&out.path().join("recording.rrd"));
    let n = expected_frames(summary.steps, 500);

    // The tool's peak temperature, one value per frame: 20 °C at the start, hotter by the end.
    let peak = frames(get(
        &rows,
        "tools/pick/peak_temperature_c",
        "Scalars:scalars",
    ));
    assert_eq!(peak.len(), n);
    assert_eq!(peak[0].numbers, vec![20.0]);
    let last_peak = peak.last().unwrap().numbers[0];
    assert!(last_peak > 20.5, "the pick's peak is {last_peak} °C");

    // The thermal nodes, coloured, on every frame; one colour at the start (all at initial_c).
    let nodes = frames(get(&rows, "tools/pick/temperature", "Points2D:positions"));
    let node_colors = frames(get(&rows, "tools/pick/temperature", "Points2D:colors"));
    assert_eq!((nodes.len(), node_colors.len()), (n, n));
    assert!(nodes[0].len > 100, "{} thermal nodes", nodes[0].len);
    assert_eq!(node_colors[0].len, nodes[0].len);
    assert_eq!(distinct(node_colors[0]), 1);
    assert!(distinct(node_colors.last().unwrap()) > 1);

    // The outline as segments, each with its colour.
    let outline = frames(get(&rows, "tools/pick", "LineStrips2D:strips"));
    let outline_colors = frames(get(&rows, "tools/pick", "LineStrips2D:colors"));
    assert_eq!(outline.len(), n);
    assert!(outline[0].len > 3);
    assert_eq!(outline_colors.last().unwrap().len, outline[0].len);

    // Particles coloured by temperature: all alike at the start, not by the end.
    let particles = frames(get(&rows, "particles", "Points2D:colors"));
    assert_eq!(particles.len(), n);
    assert_eq!(particles[0].len, summary.particles);
    assert_eq!(distinct(particles[0]), 1);
    assert!(distinct(particles.last().unwrap()) > 1);
}

#[test]
fn a_heated_3d_cut_recolours_the_tool_mesh_on_every_frame() {
    let out = tempfile::tempdir().unwrap();
    let summary = run(
        "tests/scenes/small_pick_heat_3d.ron",
        Some(1000),
        out.path(),
    );
    let rows = read_rows(&out.path().join("recording.rrd"));
    let n = expected_frames(summary.steps, 200);

    // The mesh's shape is static, its vertex colours are on the timeline, one per vertex.
    let positions = get(&rows, "tools/pick/body", "Mesh3D:vertex_positions");
    assert!(positions.len() == 1 && positions[0].step.is_none());
    let colors = get(&rows, "tools/pick/body", "Mesh3D:vertex_colors");
    assert!(colors.iter().all(|r| r.step.is_some()));
    assert_eq!(colors.len(), n);
    assert!(colors.iter().all(|r| r.len == positions[0].len));
    assert!(!rows.contains_key(&(
        "tools/pick/body".to_owned(),
        "Mesh3D:albedo_factor".to_owned()
    )));
    assert_eq!(
        frames(get(
            &rows,
            "tools/pick/peak_temperature_c",
            "Scalars:scalars"
        ))
        .len(),
        n
    );
    assert_eq!(frames(get(&rows, "particles", "Points3D:colors")).len(), n);
}

#[test]
fn without_heat_the_recording_has_no_temperatures() {
    let out = tempfile::tempdir().unwrap();
    run("tests/scenes/small_pick_3d.ron", Some(0), out.path());
    let rows = read_rows(&out.path().join("recording.rrd"));
    assert!(
        rows.keys().all(|(e, _)| !e.contains("temperature")),
        "{:?}",
        rows.keys().collect::<Vec<_>>()
    );
    let body = |c: &str| rows.get(&("tools/pick/body".to_owned(), c.to_owned()));
    assert!(body("Mesh3D:vertex_colors").is_none());
    assert!(body("Mesh3D:albedo_factor").is_some_and(|r| r[0].step.is_none()));
}

#[test]
fn color_by_temperature_without_a_heat_section_is_refused() {
    let path = Path::new("tests/scenes/small_pick_2d.ron");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("color_by: Fragment", "color_by: Temperature");
    let err = SceneFile::parse(path, text).unwrap_err();
    assert!(
        err.message
            .contains("color_by: Temperature needs a heat section"),
        "{err}"
    );
    assert!(err.line > 0, "{err}");
}

#[test]
fn a_worn_2d_tool_records_its_wear_map_on_every_frame() {
    let out = tempfile::tempdir().unwrap();
    let summary = run("tests/scenes/small_pick_wear_2d.ron", None, out.path());
    let rows = read_rows(&out.path().join("recording.rrd"));
    let n = expected_frames(summary.steps, 500);

    // The map: one point per outline vertex on every frame, all at depth 0 at the start.
    let map = frames(get(&rows, "tools/pick/wear", "Points2D:positions"));
    let colors = frames(get(&rows, "tools/pick/wear", "Points2D:colors"));
    assert_eq!((map.len(), colors.len()), (n, n));
    assert_eq!(distinct(colors[0]), 1);
    assert!(distinct(colors.last().unwrap()) > 1);

    // The deepest wear (mm): 0 at the start, never shallower, the summary's at the end.
    let depth = frames(get(&rows, "tools/pick/max_depth_mm", "Scalars:scalars"));
    let depth: Vec<f64> = depth.iter().map(|r| r.numbers[0]).collect();
    assert_eq!(depth.len(), n);
    assert_eq!(depth[0], 0.0);
    assert!(depth.windows(2).all(|w| w[1] >= w[0]), "{depth:?}");
    assert!(*depth.last().unwrap() > 0.0, "{depth:?}");
}

#[test]
fn a_worn_3d_tool_logs_its_mesh_again_after_each_reshape() {
    let out = tempfile::tempdir().unwrap();
    let path = Path::new("tests/scenes/small_pick_heat_3d.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let end = text.rfind(')').unwrap();
    let worn = format!(
        "{}    wear: (acceleration: 1.0e6, reshape: (interval: 100)),\n)",
        &text[..end]
    );
    let file = SceneFile::parse(path, worn).expect("scene parses");
    // The pick reaches the rock after about 1 500 steps.
    let summary = run_file(&file, Some(4000), out.path());
    let rows = read_rows(&out.path().join("recording.rrd"));
    let n = expected_frames(summary.steps, 200);

    // The body's mesh is on the timeline (it changes), logged at the first frame and again
    // at the frames after reshapes, never more often than once a frame.
    let meshes = get(&rows, "tools/pick/body", "Mesh3D:vertex_positions");
    assert!(meshes.iter().all(|r| r.step.is_some()));
    let wear = serde_json::to_string(&summary.physics).unwrap();
    assert!(
        meshes.len() > 1 && meshes.len() <= n,
        "{} meshes; {wear}",
        meshes.len()
    );
    assert_eq!(meshes[0].step, Some(0));
    // Heated too: its vertex colours on every frame, one per vertex of the mesh of that frame.
    let colors = get(&rows, "tools/pick/body", "Mesh3D:vertex_colors");
    assert_eq!(colors.len(), n);
    let last_mesh = meshes.last().unwrap();
    assert_eq!(colors.last().unwrap().len, last_mesh.len);
    // The wear map, a mesh in the world, on every frame.
    assert_eq!(
        frames(get(&rows, "tools/pick/wear", "Mesh3D:vertex_positions")).len(),
        n
    );
}

#[test]
fn held_particles_are_recorded_from_the_first_frame() {
    let out = tempfile::tempdir().unwrap();
    let file = SceneFile::load(Path::new("scenes/lab_pick_2d_quick.ron")).unwrap();
    let summary = run_file(&file, Some(1000), out.path());
    let rows = read_rows(&out.path().join("recording.rrd"));
    let held = frames(get(&rows, "supports/base", "Points2D:positions"));
    let interval = file.scene.output.rerun_interval;
    assert_eq!(held.len(), expected_frames(summary.steps, interval));
    assert_eq!(held[0].step, Some(0));
    assert!(held[0].len > 0);
}
