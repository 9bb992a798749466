//! `rockcut validate`: the cutting-force validation of docs/validation.md. Four studies on the
//! pick scenes — the cutting speed (2D, 3D) and the depth of cut (2D, 3D) — run as `rockcut
//! study` runs them (finished cases are kept), then one page, `validation.md`, with the tables,
//! the quasi-static speed, the fitted exponent of force against depth beside the theories, and
//! the plots.

pub mod theory;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::AppError;
use crate::files::write_files_into;
use crate::study::{run_study, Study, Table, Vary};
use crate::view::plot::{LinePlot, Series};
use theory::Rock;

/// One study of the validation.
pub struct Sweep {
    pub name: &'static str,
    /// Its plot's file name.
    png: &'static str,
    /// The scene, relative to the scenes folder.
    pub scene: &'static str,
    pub field: &'static str,
    pub xs: &'static [f64],
    pub x_label: &'static str,
    /// The scene value (RON) of each x.
    value: fn(f64) -> String,
    /// The packing seeds each x runs with: the results are their means, with the scatter.
    seeds: &'static [u64],
    /// Settings every case runs with: a sharp pick (no wear) as the theories assume, and no heat
    /// where it only costs time (it does not act on the mechanics without wear).
    fixed: &'static [(&'static str, &'static str)],
    kind: Kind,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Speed,
    /// Depth sweeps with the theories of a 2D section or a 3D conical pick.
    Depth2d,
    Depth3d,
}

/// The validation's studies. The pick scenes' tops are at y = 40 mm (2D) and 30 mm (3D); the
/// depth sweeps move the apex, the speed sweeps the velocity (each scene ends after a travel).
pub const SWEEPS: [Sweep; 4] = [
    Sweep {
        name: "speed_2d",
        png: "speed_2d.png",
        scene: "pick_cut_2d.ron",
        field: "tools.pick.motion.velocity",
        xs: &[0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0],
        x_label: "cutting speed (m/s)",
        value: |v| format!("({v:?}, 0.0, 0.0)"),
        seeds: &[11, 12, 13],
        fixed: SHARP_2D,
        kind: Kind::Speed,
    },
    Sweep {
        name: "depth_2d",
        png: "depth_2d.png",
        scene: "pick_cut_2d.ron",
        field: "tools.pick.position",
        xs: &[2.0, 4.0, 8.0, 12.0],
        x_label: "depth of cut (mm)",
        value: |d| format!("(-0.002, {:?}, 0.0)", round(0.040 - d * 1e-3)),
        seeds: &[11, 12, 13],
        // At 1 m/s rather than the scene's quasi-static 0.25 m/s: four times cheaper.
        fixed: &[
            ("wear", "None"),
            ("heat", "None"),
            ("tools.pick.motion.velocity", "(1.0, 0.0, 0.0)"),
        ],
        kind: Kind::Depth2d,
    },
    Sweep {
        name: "speed_3d",
        png: "speed_3d.png",
        scene: "pick_cut_3d.ron",
        field: "tools.pick.motion.velocity",
        xs: &[1.0, 2.0, 5.0, 10.0],
        x_label: "cutting speed (m/s)",
        value: |v| format!("({v:?}, 0.0, 0.0)"),
        seeds: &[4],
        fixed: SHARP_3D,
        kind: Kind::Speed,
    },
    Sweep {
        name: "depth_3d",
        png: "depth_3d.png",
        scene: "pick_cut_3d.ron",
        field: "tools.pick.position",
        xs: &[3.0, 4.5, 6.0, 8.0],
        x_label: "depth of cut (mm)",
        value: |d| format!("(-0.002, {:?}, 0.015)", round(0.030 - d * 1e-3)),
        seeds: &[4],
        fixed: SHARP_3D,
        kind: Kind::Depth3d,
    },
];

/// The pick cuts wear their picks; the sweeps measure the sharp pick (in 2D without heat, as
/// the sweeps were first measured).
const SHARP_2D: &[(&str, &str)] = &[("wear", "None"), ("heat", "None")];
const SHARP_3D: &[(&str, &str)] = &[("wear", "None")];

/// `x` to 0.1 µm, so that the scene value reads as typed (0.032, not 0.031999999999999994).
fn round(x: f64) -> f64 {
    (x * 1e7).round() / 1e7
}

/// The pick of the scenes: an 80° cone at 50° attack, so that its 2D section has a vertical
/// rake face (α = 0), and tool–rock friction 0.4.
const CONE_ANGLE_DEG: f64 = 80.0;
const RAKE_DEG: f64 = 0.0;
const TOOL_FRICTION: f64 = 0.4;

/// One x's results, means over its seeds: the steady means (N or N/m) with the standard
/// deviation of the cutting force over the seeds, the 95th percentile and the specific energy
/// (MJ/m³).
#[derive(Clone, Copy, Debug)]
struct Point {
    x: f64,
    cutting: f64,
    cutting_scatter: f64,
    normal: f64,
    p95: f64,
    energy: f64,
}

/// Runs the sweeps named in `only` (all when empty) from the scenes in `scenes` into `out` and
/// writes `validation.md` and the plots there; returns the page.
pub fn validate(
    scenes: &Path,
    out: &Path,
    only: &[String],
    jobs: usize,
    threads: usize,
) -> Result<String, AppError> {
    if let Some(unknown) = only.iter().find(|n| SWEEPS.iter().all(|s| s.name != *n)) {
        let names: Vec<&str> = SWEEPS.iter().map(|s| s.name).collect();
        return Err(AppError(format!(
            "--only {unknown}: no such sweep; the sweeps are {}",
            names.join(", ")
        )));
    }
    let mut page = String::from("# Cutting-force validation (written by `rockcut validate`)\n\n");
    let mut files: Vec<(&str, Vec<u8>)> = Vec::new();
    for sweep in SWEEPS
        .iter()
        .filter(|s| only.is_empty() || only.iter().any(|n| n == s.name))
    {
        let scene = scenes.join(sweep.scene);
        let mut varies = vec![
            Vary {
                field: sweep.field.into(),
                values: sweep.xs.iter().map(|&x| (sweep.value)(x)).collect(),
            },
            Vary {
                field: "specimens.0.packing.seed".into(),
                values: sweep.seeds.iter().map(u64::to_string).collect(),
            },
        ];
        varies.extend(sweep.fixed.iter().map(|(field, value)| Vary {
            field: (*field).into(),
            values: vec![(*value).into()],
        }));
        let study = Study::plan(&scene, varies)?;
        let table = run_study(&study, &out.join(sweep.name), jobs, threads)?;
        let points = points_of(sweep, &table);
        page.push_str(&section(sweep, &scene, &points));
        files.push((sweep.png, plot(sweep, &points).png()));
    }
    files.push(("validation.md", page.clone().into_bytes()));
    write_files_into(out, &files)?;
    Ok(page)
}

fn points_of(sweep: &Sweep, table: &Table) -> Vec<Point> {
    let metrics = crate::study::metrics();
    let metric = |name: &str| {
        metrics
            .iter()
            .position(|(n, _)| *n == name)
            .expect("a study metric")
    };
    let [fc, fn_, p95, se] = [
        "steady_cutting_force_n",
        "steady_normal_force_n",
        "p95_cutting_force_n",
        "specific_energy_mj_per_m3",
    ]
    .map(metric);
    // The cases run the seeds fastest: one chunk of rows per x.
    sweep
        .xs
        .iter()
        .zip(table.rows.chunks(sweep.seeds.len()))
        .map(|(&x, rows)| {
            let values = |k: usize| -> Vec<f64> {
                rows.iter()
                    .map(|r| r.metrics[k].unwrap_or(f64::NAN))
                    .collect()
            };
            let mean = |k: usize| values(k).iter().sum::<f64>() / rows.len() as f64;
            let cutting = mean(fc);
            let scatter = values(fc)
                .iter()
                .map(|v| (v - cutting).powi(2))
                .sum::<f64>()
                / (rows.len().max(2) - 1) as f64;
            Point {
                x,
                cutting,
                cutting_scatter: scatter.sqrt(),
                normal: mean(fn_),
                p95: mean(p95),
                energy: mean(se),
            }
        })
        .collect()
}

/// The page's section of one sweep: its command, its table and what it finds.
fn section(sweep: &Sweep, scene: &Path, points: &[Point]) -> String {
    let unit = if sweep.name.ends_with("2d") {
        "N/m"
    } else {
        "N"
    };
    let mut s = format!(
        "## {}\n\n`{}` with {} = {}, each with the packing seeds {:?}{} (means over the seeds; \
         the cases are those of `rockcut study {} --vary {}=… --vary specimens.0.packing.seed=…`).\n\n\
         ![{}]({})\n\n",
        sweep.name,
        scene.display(),
        sweep.field,
        sweep
            .xs
            .iter()
            .map(|&x| (sweep.value)(x))
            .collect::<Vec<_>>()
            .join(", "),
        sweep.seeds,
        sweep
            .fixed
            .iter()
            .map(|(f, v)| format!(", {f} = {v}"))
            .collect::<String>(),
        scene.display(),
        sweep.field,
        sweep.name,
        sweep.png,
    );
    let theory_head = match sweep.kind {
        Kind::Speed => "",
        Kind::Depth2d => " Evans chisel | Nishimatsu |",
        Kind::Depth3d => " Evans point attack | Goktan |",
    };
    let _ = writeln!(
        s,
        "| {} | Fc steady ({unit}) | ± over seeds | Fn steady ({unit}) | Fn/Fc | Fc 95th pct ({unit}) | specific energy (MJ/m³) |{theory_head}",
        sweep.x_label
    );
    let columns = 7 + if sweep.kind == Kind::Speed { 0 } else { 2 };
    let _ = writeln!(s, "|{}", "---|".repeat(columns));
    for p in points {
        let _ = write!(
            s,
            "| {} | {:.0} | {:.0} | {:.0} | {:.2} | {:.0} | {:.2} |",
            p.x,
            p.cutting,
            p.cutting_scatter,
            p.normal,
            p.normal / p.cutting,
            p.p95,
            p.energy
        );
        if let Some([a, b]) = theories(sweep.kind, p.x * 1e-3) {
            let _ = write!(s, " {a:.0} | {b:.0} |");
        }
        s.push('\n');
    }
    s.push('\n');
    s.push_str(&match sweep.kind {
        Kind::Speed => quasi_static_finding(points),
        Kind::Depth2d | Kind::Depth3d => depth_finding(sweep.kind, points),
    });
    s.push_str("\n\n");
    s
}

/// The two theories' forces at depth `d` (m), for a depth sweep.
fn theories(kind: Kind, d: f64) -> Option<[f64; 2]> {
    let rock = Rock::PAPER_SANDSTONE;
    let (cone, rake) = (CONE_ANGLE_DEG.to_radians(), RAKE_DEG.to_radians());
    match kind {
        Kind::Speed => None,
        Kind::Depth2d => Some([
            theory::evans_chisel_n_per_m(&rock, d, rake),
            theory::nishimatsu_n_per_m(&rock, d, rake, TOOL_FRICTION),
        ]),
        Kind::Depth3d => Some([
            theory::evans_point_attack_n(&rock, d, cone),
            theory::goktan_point_attack_n(&rock, d, cone, TOOL_FRICTION),
        ]),
    }
}

/// The highest speed up to which the steady cutting and normal forces and the specific
/// energy all stay within 10 % of their values at the lowest speed, and the same for the two
/// forces alone (the specific energy, work over detached volume, includes the entry).
fn quasi_static_finding(points: &[Point]) -> String {
    let Some(slowest) = points.first() else {
        return String::new();
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 0.1 * b.abs();
    let forces_close =
        |p: &Point| close(p.cutting, slowest.cutting) && close(p.normal, slowest.normal);
    let limit = |within: &dyn Fn(&Point) -> bool| -> Option<f64> {
        let n = points.iter().take_while(|p| within(p)).count();
        (n > 1).then(|| points[n - 1].x)
    };
    let say = |what: &str, limit: Option<f64>| match limit {
        Some(v) => format!(
            "{what} stay within 10 % of their values at {} m/s up to **{v} m/s**.",
            slowest.x
        ),
        None => format!(
            "{what}: **no quasi-static range** — already {} m/s changes one by more than 10 % \
             from its value at {} m/s.",
            points.get(1).map_or(f64::NAN, |p| p.x),
            slowest.x
        ),
    };
    let all = limit(&|p: &Point| forces_close(p) && close(p.energy, slowest.energy));
    format!(
        "{} {}",
        say("Cutting force, normal force and specific energy", all),
        say("The two forces alone", limit(&forces_close))
    )
}

/// The fitted exponent of the steady cutting force against depth, beside the theory's.
fn depth_finding(kind: Kind, points: &[Point]) -> String {
    let fit = |f: &dyn Fn(&Point) -> f64| {
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x * 1e-3, f(p))).collect();
        theory::power_law_fit(&xy)
    };
    let expected = if kind == Kind::Depth2d { 1 } else { 2 };
    let ratios: Vec<f64> = points.iter().map(|p| p.normal / p.cutting).collect();
    let ratio = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
    let against: Vec<String> = points
        .iter()
        .filter_map(|p| {
            let [a, b] = theories(kind, p.x * 1e-3)?;
            Some(format!(
                "{} mm: {:.2}× / {:.2}×",
                p.x,
                p.cutting / a,
                p.cutting / b
            ))
        })
        .collect();
    match fit(&|p| p.cutting) {
        Some((b, _)) => format!(
            "Fitted F ∝ d^**{b:.2}** (theory: d^{expected}); mean Fn/Fc {ratio:.2}; simulated \
             over the two theories: {}.",
            against.join(", ")
        ),
        None => "Too few positive forces to fit an exponent.".into(),
    }
}

fn plot(sweep: &Sweep, points: &[Point]) -> LinePlot {
    let line = |label: &str, f: &dyn Fn(&Point) -> f64, color: [u8; 3]| Series {
        label: label.into(),
        points: points.iter().map(|p| (p.x, f(p))).collect(),
        color,
    };
    let mut series = vec![
        line("cutting (steady mean)", &|p| p.cutting, [31, 119, 180]),
        line("normal (steady mean)", &|p| p.normal, [214, 39, 40]),
    ];
    if sweep.kind != Kind::Speed {
        let names = if sweep.kind == Kind::Depth2d {
            ["Evans chisel", "Nishimatsu"]
        } else {
            ["Evans point attack", "Goktan"]
        };
        for (k, (name, color)) in names
            .iter()
            .zip([[90, 90, 90], [160, 160, 160]])
            .enumerate()
        {
            series.push(line(
                name,
                &|p| theories(sweep.kind, p.x * 1e-3).map_or(f64::NAN, |t| t[k]),
                color,
            ));
        }
    }
    LinePlot {
        title: format!("{}: steady forces", sweep.name),
        x_label: sweep.x_label.into(),
        y_label: if sweep.name.ends_with("2d") {
            "force (N/m)".into()
        } else {
            "force (N)".into()
        },
        series,
    }
}

/// The default output folder.
pub fn default_out() -> PathBuf {
    PathBuf::from("runs").join("validation")
}
