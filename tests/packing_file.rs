//! `packing: File(path: …)`: a packing read from a CSV is bonded exactly as the same particles
//! packed by rockcut, in 2D and 3D, and a bad file is refused with its line and the fix.

use std::path::Path;

use rockcut::scene::setup::prepare;
use rockcut::scene::SceneFile;

const PACKED: &str = "packing: Random(r_min: 0.3e-3, r_max: 0.45e-3, seed: 5)";
const PACKED_3D: &str = "packing: Random(r_min: 0.5e-3, r_max: 0.75e-3, seed: 6)";

/// The scene `scene` with its packing replaced by `packing.csv` holding `rows` under `header`.
fn scene_with_file(dir: &Path, scene: &str, packed: &str, header: &str, rows: &str) -> SceneFile {
    let text = std::fs::read_to_string(scene).unwrap();
    assert!(text.contains(packed), "{scene} lacks {packed}");
    std::fs::write(dir.join("packing.csv"), format!("{header}\n{rows}")).unwrap();
    let path = dir.join("scene.ron");
    let text = text.replace(packed, "packing: File(path: \"packing.csv\")");
    std::fs::write(&path, &text).unwrap();
    SceneFile::load(&path).unwrap()
}

/// Writes the particles of `scene` as CSV rows and reads them back as a File packing: the same
/// particles (bit for bit) and the same bonds.
fn round_trip(scene: &str, packed: &str, header: &str, columns: usize) {
    let original = prepare(&SceneFile::load(Path::new(scene)).unwrap()).unwrap();
    let p = &original.setup.particles;
    let rows: String = (0..p.len())
        .map(|i| {
            let x = p.position[i];
            let coordinates = [x.x, x.y, x.z];
            let cells: Vec<String> = coordinates[..columns]
                .iter()
                .chain([&p.radius[i]])
                .map(|v| format!("{v:?}"))
                .collect();
            cells.join(",") + "\n"
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let file = scene_with_file(dir.path(), scene, packed, header, &rows);
    let read = prepare(&file).unwrap();
    let q = &read.setup.particles;
    assert_eq!(q.position, p.position);
    assert_eq!(q.radius, p.radius);
    let bonds = |b: &rockcut_systems::bonds::Bonds| -> Vec<(u32, u32, u64)> {
        b.list
            .iter()
            .map(|b| (b.i, b.j, b.rest_length.to_bits()))
            .collect()
    };
    assert_eq!(bonds(&read.setup.bonds), bonds(&original.setup.bonds));
    assert!(!read.setup.bonds.list.is_empty());
}

#[test]
fn a_2d_packing_read_from_a_file_bonds_as_the_packed_one() {
    round_trip("tests/scenes/small_pick_2d.ron", PACKED, "x,y,r", 2);
}

#[test]
fn a_3d_packing_with_the_run_outputs_column_names_bonds_as_the_packed_one() {
    round_trip(
        "tests/scenes/small_pick_3d.ron",
        PACKED_3D,
        "x_m,y_m,z_m,radius_m",
        3,
    );
}

#[test]
fn a_bad_packing_file_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("tests/scenes/small_pick_2d.ron").unwrap();
    let cases = [
        (
            "x,y,radius",
            "0.001,0.001,NaN\n",
            "line 2: \"NaN\" is not a finite number",
        ),
        ("x,y", "0.001,0.001\n", "no column r"),
        (
            "x,y,r",
            "0.001,0.001,0.0004\n0.5,0.001,0.0004\n",
            "line 3: the centre",
        ),
        ("x,y,r", "0.001,0.001,-0.0004\n", "must be > 0"),
    ];
    for (header, rows, expected) in cases {
        std::fs::write(dir.path().join("packing.csv"), format!("{header}\n{rows}")).unwrap();
        let path = dir.path().join("scene.ron");
        std::fs::write(
            &path,
            text.replace(PACKED, "packing: File(path: \"packing.csv\")"),
        )
        .unwrap();
        let err = SceneFile::load(&path).unwrap_err().to_string();
        assert!(err.contains(expected), "{err}");
        assert!(err.contains("packing.csv"), "{err}");
    }
}
