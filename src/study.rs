//! `rockcut study`: a parameter study. The cases are every combination of the varied values; each
//! runs as its own `rockcut run --set …` process into its own folder, at most `jobs` at once,
//! and finished cases are skipped when the study is run again. `collect` builds one table
//! (`study.csv`) and plots of the headline results against the varied values from the case
//! folders, wherever they were run: here, or as a Slurm job array (`emit_slurm`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::AppError;
use crate::files::write_files_into;
use crate::physics::registry::REGISTRY;
use crate::run::summary_figures::{SteadyFigures, SummaryFigures};
use crate::scene::edit::Setting;
use crate::scene::SceneFile;
use crate::view::plot::{LinePlot, Series};

/// One `--vary FIELD=V1,V2,…`: a scene path and its values (RON text each).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Vary {
    pub field: String,
    pub values: Vec<String>,
}

impl std::str::FromStr for Vary {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = || format!("`{s}` is not FIELD=V1,V2,…, e.g. tools.pick.friction=0.3,0.4,0.5");
        let (field, values) = s.split_once('=').ok_or_else(usage)?;
        let values = split_top_level(values);
        if field.trim().is_empty() || values.iter().any(String::is_empty) {
            return Err(usage());
        }
        Ok(Self {
            field: field.trim().into(),
            values,
        })
    }
}

/// `text` split at the commas outside brackets and strings: `1,(2, 3)` → `1`, `(2, 3)`.
fn split_top_level(text: &str) -> Vec<String> {
    let (mut parts, mut current, mut depth, mut quoted) = (Vec::new(), String::new(), 0i32, false);
    for c in text.chars() {
        match c {
            '"' => quoted = !quoted,
            '(' | '[' | '{' if !quoted => depth += 1,
            ')' | ']' | '}' if !quoted => depth -= 1,
            ',' if !quoted && depth == 0 => {
                parts.push(current.trim().to_owned());
                current.clear();
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    parts.push(current.trim().to_owned());
    parts
}

/// A study on disk: `study.json` in its folder.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    /// The scene every case starts from (absolute path).
    pub scene: PathBuf,
    pub varies: Vec<Vary>,
    pub cases: Vec<Case>,
}

/// One case: its folder (relative to the study's) and its settings, one per varied field.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Case {
    pub name: String,
    pub settings: Vec<String>,
}

impl Study {
    /// Every combination of the varied values (the last field varies fastest), each scene
    /// checked before anything runs.
    pub fn plan(scene: &Path, varies: Vec<Vary>) -> Result<Self, AppError> {
        if varies.is_empty() {
            return Err(AppError(
                "a study needs at least one --vary FIELD=V1,V2,…, e.g. --vary tools.pick.friction=0.3,0.5".into(),
            ));
        }
        let scene = std::fs::canonicalize(scene).map_err(|e| {
            AppError(format!(
                "{}: cannot read the scene file: {e}",
                scene.display()
            ))
        })?;
        let mut combos: Vec<Vec<String>> = vec![Vec::new()];
        for v in &varies {
            combos = combos
                .iter()
                .flat_map(|c| {
                    v.values.iter().map(move |value| {
                        let mut next = c.clone();
                        next.push(format!("{}={value}", v.field));
                        next
                    })
                })
                .collect();
        }
        let cases: Vec<Case> = combos
            .into_iter()
            .enumerate()
            .map(|(k, settings)| Case {
                name: format!("case_{k:03}"),
                settings,
            })
            .collect();
        for case in &cases {
            let settings = case.parsed_settings()?;
            SceneFile::load_with(&scene, &settings).map_err(|e| {
                AppError(format!("{} ({}): {e}", case.name, case.settings.join(" ")))
            })?;
        }
        Ok(Self {
            scene,
            varies,
            cases,
        })
    }

    pub fn load(dir: &Path) -> Result<Self, AppError> {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            AppError(format!(
                "{}: cannot read the study ({e}); is {} a study folder written by `rockcut study`?",
                path.display(),
                dir.display()
            ))
        })?;
        serde_json::from_str(&text)
            .map_err(|e| AppError(format!("{}: not a study file: {e}", path.display())))
    }

    /// Writes `study.json` and every case's folder with its `case.json`.
    fn write(&self, dir: &Path) -> Result<(), AppError> {
        let json = serde_json::to_string_pretty(self).expect("a study serialises");
        write_in(dir, "study.json", json.as_bytes())?;
        for case in &self.cases {
            let json = serde_json::to_string_pretty(case).expect("a case serialises");
            write_in(&dir.join(&case.name), "case.json", json.as_bytes())?;
        }
        Ok(())
    }
}

impl Case {
    fn parsed_settings(&self) -> Result<Vec<Setting>, AppError> {
        self.settings
            .iter()
            .map(|s| s.parse().map_err(AppError))
            .collect()
    }

    /// Whether this case's folder holds a finished run of this case: a complete summary beside
    /// the scene it ran (`scene.ron`) equal to the study's scene with these settings, so that a
    /// changed scene or changed values run again.
    fn finished(&self, scene: &Path, dir: &Path) -> bool {
        let case_dir = dir.join(&self.name);
        let expected = std::fs::read_to_string(scene)
            .ok()
            .zip(self.parsed_settings().ok())
            .and_then(|(text, settings)| crate::scene::edit::apply_all(&text, &settings).ok());
        let ran = std::fs::read_to_string(case_dir.join("scene.ron")).ok();
        expected
            .zip(ran)
            .is_some_and(|(expected, ran)| same_values(&expected, &ran))
            && SummaryFigures::read(&case_dir).is_ok_and(|s| s.is_some_and(|s| s.completed))
    }

    /// The `rockcut run` arguments of this case.
    fn run_args(&self, scene: &Path, dir: &Path, threads: usize) -> Vec<String> {
        let mut args = vec!["run".to_owned(), scene.display().to_string()];
        for s in &self.settings {
            args.extend(["--set".to_owned(), s.clone()]);
        }
        args.extend([
            "--out".to_owned(),
            dir.join(&self.name).display().to_string(),
            "--threads".to_owned(),
            threads.to_string(),
            "--quiet".to_owned(),
        ]);
        args
    }
}

/// `bytes` into `dir/name`, the folder made if needed ([`write_files_into`]).
/// Whether two scene texts hold the same values: comments and layout aside (a comment edited in
/// the scene does not make its finished cases run again).
fn same_values(a: &str, b: &str) -> bool {
    without_comments_and_spaces(a) == without_comments_and_spaces(b)
}

/// RON text without its `//` and `/* */` comments, trailing commas and the whitespace outside
/// strings.
fn without_comments_and_spaces(text: &str) -> String {
    let (mut out, mut chars, mut quoted) = (String::new(), text.chars().peekable(), false);
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                quoted = !quoted;
                out.push(c);
            }
            '\\' if quoted => {
                out.push(c);
                out.extend(chars.next());
            }
            '/' if !quoted && chars.peek() == Some(&'/') => {
                chars.by_ref().find(|&c| c == '\n');
            }
            '/' if !quoted && chars.peek() == Some(&'*') => {
                chars.next();
                let mut last = ' ';
                chars
                    .by_ref()
                    .find(|&c| std::mem::replace(&mut last, c) == '*' && c == '/');
            }
            c if c.is_whitespace() && !quoted => {}
            ')' | ']' | '}' if !quoted => {
                if out.ends_with(',') {
                    out.pop();
                }
                out.push(c);
            }
            c => out.push(c),
        }
    }
    out
}

fn write_in(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), AppError> {
    write_files_into(dir, &[(name, bytes.to_vec())])
}

/// Runs the study's unfinished cases, at most `jobs` at once with `threads` threads each, then
/// collects the table. A failed case is reported and left out of the table; the others run on.
pub fn run_study(
    study: &Study,
    dir: &Path,
    jobs: usize,
    threads: usize,
) -> Result<Table, AppError> {
    study.write(dir)?;
    let exe = std::env::current_exe()
        .map_err(|e| AppError(format!("cannot find the rockcut executable: {e}")))?;
    let todo: Vec<&Case> = study
        .cases
        .iter()
        .filter(|c| !c.finished(&study.scene, dir))
        .collect();
    let skipped = study.cases.len() - todo.len();
    if skipped > 0 {
        println!(
            "{skipped} of {} cases already finished; skipped",
            study.cases.len()
        );
    }
    let next = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    let done = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(todo.len()) {
            scope.spawn(|| {
                while let Some(case) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let started = Instant::now();
                    let result = run_case(&exe, study, case, dir, threads);
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    let what = format!(
                        "[{k}/{}] {} {}",
                        todo.len(),
                        case.name,
                        case.settings.join(" ")
                    );
                    match result {
                        Ok(()) => {
                            println!("{what}: done in {:.1} s", started.elapsed().as_secs_f64())
                        }
                        Err(e) => {
                            println!("{what}: FAILED: {e}");
                            failed
                                .lock()
                                .expect("no poisoned lock")
                                .push(case.name.clone());
                        }
                    }
                }
            });
        }
    });
    let table = collect(dir)?;
    let failed = failed.into_inner().expect("no poisoned lock");
    if failed.is_empty() {
        Ok(table)
    } else {
        Err(AppError(format!(
            "{} of {} cases failed ({}); their logs are run.log in their folders; the table of the others is {}",
            failed.len(),
            study.cases.len(),
            failed.join(", "),
            dir.join("study.csv").display()
        )))
    }
}

fn run_case(
    exe: &Path,
    study: &Study,
    case: &Case,
    dir: &Path,
    threads: usize,
) -> Result<(), String> {
    let case_dir = dir.join(&case.name);
    let log_path = case_dir.join("run.log");
    let log = std::fs::File::create(&log_path)
        .map_err(|e| format!("{}: cannot write: {e}", log_path.display()))?;
    let status = Command::new(exe)
        .args(case.run_args(&study.scene, dir, threads))
        .stdout(log.try_clone().map_err(|e| e.to_string())?)
        .stderr(log)
        .status()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    if status.success() {
        Ok(())
    } else {
        let log = std::fs::read_to_string(&log_path).unwrap_or_default();
        let last = log
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        Err(format!("{status}: {last}"))
    }
}

/// Writes the study, its case folders, `cases.txt` (one `rockcut run` command per case, which
/// skips a finished case) and `study.sbatch`, a Slurm job array running line k of `cases.txt`
/// as task k. Returns the script's path.
pub fn emit_slurm(
    study: &Study,
    dir: &Path,
    jobs: usize,
    threads: usize,
) -> Result<PathBuf, AppError> {
    study.write(dir)?;
    let dir =
        std::fs::canonicalize(dir).map_err(|e| AppError(format!("{}: {e}", dir.display())))?;
    let mut lines = String::new();
    for case in &study.cases {
        let summary = dir.join(&case.name).join("summary.json");
        let args: Vec<String> = case
            .run_args(&study.scene, &dir, threads)
            .iter()
            .map(|a| shell_quote(a))
            .collect();
        lines.push_str(&format!(
            "grep -qs '\"completed\": true' {} || \"${{ROCKCUT:-rockcut}}\" {}\n",
            shell_quote(&summary.display().to_string()),
            args.join(" ")
        ));
    }
    write_in(&dir, "cases.txt", lines.as_bytes())?;
    let name = study
        .scene
        .file_stem()
        .map_or("study".into(), |s| s.to_string_lossy().into_owned());
    let script = format!(
        "#!/bin/bash\n\
         # A parameter study of {scene} as a Slurm job array: task k runs line k+1 of cases.txt\n\
         # (a case already finished is skipped). Submit with `sbatch {script}`; when all tasks\n\
         # are done, `rockcut study --collect {dir}` builds study.csv and the plots.\n\
         # ROCKCUT names the rockcut executable on the cluster (default: rockcut on PATH).\n\
         #SBATCH --job-name=rockcut-{name}\n\
         #SBATCH --array=0-{last}%{jobs}\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --output={dir}/case_%3a/slurm.log\n\
         set -euo pipefail\n\
         line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {cases})\n\
         eval \"$line\"\n",
        scene = study.scene.display(),
        script = dir.join("study.sbatch").display(),
        dir = dir.display(),
        last = study.cases.len() - 1,
        jobs = jobs.max(1),
        cases = shell_quote(&dir.join("cases.txt").display().to_string()),
    );
    write_in(&dir, "study.sbatch", script.as_bytes())?;
    Ok(dir.join("study.sbatch"))
}

fn shell_quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_./=:+".contains(c))
    {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The study's results: one row per case.
#[derive(Clone, Debug)]
pub struct Table {
    pub fields: Vec<String>,
    pub rows: Vec<Row>,
}

#[derive(Clone, Debug)]
pub struct Row {
    pub case: String,
    /// The value of each varied field (RON text).
    pub values: Vec<String>,
    /// `finished`, `interrupted` or `missing`.
    pub status: &'static str,
    /// One per [`metrics`] entry; `None` where the run has no such result.
    pub metrics: Vec<Option<f64>>,
}

/// The cut's results tabulated and plotted: column name and plot axis label; they are read from
/// a run's `summary.json` by [`metrics_of`] (sums and maxima over the scene's tools). Each
/// physics adds its own after them (`AppPhysics::study_metrics`).
const CUT_METRICS: [(&str, &str); 8] = [
    (
        "mean_cutting_force_n",
        "mean cutting force over the run (N)",
    ),
    ("steady_cutting_force_n", "steady mean cutting force (N)"),
    (
        "steady_cutting_force_error_n",
        "standard error of the steady mean cutting force (N)",
    ),
    ("steady_normal_force_n", "steady mean normal force (N)"),
    (
        "p95_cutting_force_n",
        "95th percentile of the cutting force (N)",
    ),
    (
        "lowpass_peak_cutting_force_n",
        "peak low-passed cutting force (N)",
    ),
    (
        "run_peak_cutting_force_n",
        "peak cutting force of the run (N)",
    ),
    ("specific_energy_mj_per_m3", "specific energy (MJ/m3)"),
];

/// Every result the study tabulates: the cut's, then each physics' (column, axis label).
pub fn metrics() -> Vec<(&'static str, &'static str)> {
    let physics = REGISTRY.iter().flat_map(|p| p.study_metrics());
    let physics = physics.map(|m| (m.name, m.label));
    CUT_METRICS.iter().copied().chain(physics).collect()
}

fn metrics_of(summary: &SummaryFigures) -> Vec<Option<f64>> {
    let cutting = || summary.components("cutting");
    // A steady figure of each tool's `component`.
    let steady = |component, of: fn(&SteadyFigures) -> Option<f64>| {
        summary
            .components(component)
            .filter_map(|c| c.steady.as_ref().and_then(of))
            .collect::<Vec<f64>>()
    };
    let sum = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum());
    let max = |v: Vec<f64>| v.into_iter().reduce(f64::max);
    let cut = [
        sum(cutting().filter_map(|c| c.run_mean_n).collect()),
        sum(steady("cutting", |s| s.mean_n)),
        // The tools' errors are independent: they add in quadrature.
        sum(steady("cutting", |s| s.mean_standard_error_n)
            .iter()
            .map(|e| e * e)
            .collect())
        .map(f64::sqrt),
        sum(steady("normal", |s| s.mean_n)),
        max(steady("cutting", |s| s.p95_n)),
        max(steady("cutting", |s| s.lowpass_peak_n)),
        max(cutting().filter_map(|c| c.run_peak_n).collect()),
        summary.specific_energy_j_per_m3.map(|e| e / 1e6),
    ];
    let physics = REGISTRY.iter().flat_map(|p| p.study_metrics());
    let read = physics.map(|m| {
        (m.read)(summary).unwrap_or_else(|e| {
            eprintln!("warning: {e}");
            None
        })
    });
    cut.into_iter().chain(read).collect()
}

/// Builds `study.csv` and one `study_<metric>.png` per result from the case folders.
pub fn collect(dir: &Path) -> Result<Table, AppError> {
    let study = Study::load(dir)?;
    let rows: Vec<Row> = study
        .cases
        .iter()
        .map(|case| {
            let summary = SummaryFigures::read(&dir.join(&case.name)).unwrap_or_else(|e| {
                eprintln!("warning: {e}");
                None
            });
            let status = match &summary {
                Some(s) if s.completed => "finished",
                Some(_) => "interrupted",
                None => "missing",
            };
            Row {
                case: case.name.clone(),
                values: case
                    .settings
                    .iter()
                    .map(|s| s.split_once('=').map_or(s.clone(), |(_, v)| v.to_owned()))
                    .collect(),
                status,
                metrics: summary
                    .as_ref()
                    .map_or(vec![None; metrics().len()], metrics_of),
            }
        })
        .collect();
    let table = Table {
        fields: study.varies.iter().map(|v| v.field.clone()).collect(),
        rows,
    };
    write_in(dir, "study.csv", &table.csv()?)?;
    for (k, (name, _)) in metrics().iter().enumerate() {
        if table.rows.iter().any(|r| r.metrics[k].is_some()) {
            write_in(dir, &format!("study_{name}.png"), &table.plot(k).png())?;
        }
    }
    Ok(table)
}

impl Table {
    fn csv(&self) -> Result<Vec<u8>, AppError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let header: Vec<&str> = ["case"]
            .into_iter()
            .chain(self.fields.iter().map(String::as_str))
            .chain(["status"])
            .chain(metrics().iter().map(|(n, _)| *n))
            .collect();
        let io = |e: csv::Error| AppError(format!("cannot write the study table: {e}"));
        w.write_record(&header).map_err(io)?;
        for r in &self.rows {
            let record: Vec<String> = [r.case.clone()]
                .into_iter()
                .chain(r.values.iter().cloned())
                .chain([r.status.to_owned()])
                .chain(
                    r.metrics
                        .iter()
                        .map(|m| m.map_or(String::new(), |v| format!("{v:.6e}"))),
                )
                .collect();
            w.write_record(&record).map_err(io)?;
        }
        w.into_inner()
            .map_err(|e| AppError(format!("cannot write the study table: {e}")))
    }

    /// Metric `k` against the first varied field: one line per combination of the others. A
    /// field whose values are not numbers is plotted at positions 0, 1, 2, … in case order.
    fn plot(&self, k: usize) -> LinePlot {
        let numeric = self.rows.iter().all(|r| r.values[0].parse::<f64>().is_ok());
        let firsts: Vec<&String> = {
            let mut seen = Vec::new();
            for r in &self.rows {
                if !seen.contains(&&r.values[0]) {
                    seen.push(&r.values[0]);
                }
            }
            seen
        };
        let x_of = |v: &String| {
            if numeric {
                v.parse::<f64>().expect("checked numeric")
            } else {
                firsts.iter().position(|f| *f == v).expect("listed") as f64
            }
        };
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for r in &self.rows {
            let label = self.fields[1..]
                .iter()
                .zip(&r.values[1..])
                .map(|(f, v)| format!("{f}={v}"))
                .collect::<Vec<_>>()
                .join(", ");
            let point = (x_of(&r.values[0]), r.metrics[k].unwrap_or(f64::NAN));
            match groups.iter_mut().find(|(l, _)| *l == label) {
                Some((_, points)) => points.push(point),
                None => groups.push((label, vec![point])),
            }
        }
        const COLORS: [[u8; 3]; 6] = [
            [31, 119, 180],
            [214, 39, 40],
            [44, 160, 44],
            [255, 127, 14],
            [148, 103, 189],
            [120, 120, 120],
        ];
        let x_label = if numeric {
            self.fields[0].clone()
        } else {
            format!(
                "{} ({})",
                self.fields[0],
                firsts
                    .iter()
                    .enumerate()
                    .map(|(i, v)| format!("{i}: {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let label = metrics()[k].1;
        LinePlot {
            title: format!("{label} against {}", self.fields[0]),
            x_label,
            y_label: label.into(),
            series: groups
                .into_iter()
                .enumerate()
                .map(|(g, (label, mut points))| {
                    points.sort_by(|a, b| a.0.total_cmp(&b.0));
                    Series {
                        label,
                        points,
                        color: COLORS[g % COLORS.len()],
                    }
                })
                .collect(),
        }
    }

    /// The table as aligned text for the terminal.
    pub fn text(&self) -> String {
        let mut header = vec!["case".to_owned()];
        header.extend(self.fields.iter().cloned());
        header.push("status".into());
        header.extend(metrics().iter().map(|(n, _)| n.to_string()));
        let mut lines = vec![header];
        for r in &self.rows {
            let mut line = vec![r.case.clone()];
            line.extend(r.values.iter().cloned());
            line.push(r.status.into());
            line.extend(
                r.metrics
                    .iter()
                    .map(|m| m.map_or("–".into(), |v| format!("{v:.4}"))),
            );
            lines.push(line);
        }
        let widths: Vec<usize> = (0..lines[0].len())
            .map(|c| {
                lines
                    .iter()
                    .map(|l| l[c].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        lines
            .iter()
            .map(|l| {
                l.iter()
                    .zip(&widths)
                    .map(|(s, w)| format!("{s:<w$}"))
                    .collect::<Vec<_>>()
                    .join("  ")
                    .trim_end()
                    .to_owned()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_differing_in_comments_only_hold_the_same_values() {
        let a =
            "Scene(name: \"a\", dimension: D2, damping: Local(coefficient: 0.7), v: (1.0, 0.0))";
        let b = "// a comment\nScene(\n    name: \"a\", // here too\n    dimension: D2,\n    damping: Local(coefficient: 0.7),\n    v: (1.0, 0.0),\n)";
        assert!(same_values(a, b));
        assert!(!same_values(a, &a.replace("1.0", "2.0")));
        assert!(!same_values(a, &a.replace("D2", "D3")));
        assert!(!same_values(a, &a.replace("\"a\"", "\"a b\"")));
        assert!(same_values(a, &format!("/* a\nblock */{a}")));
    }

    #[test]
    fn values_split_outside_brackets() {
        let v: Vary = "tools.pick.position=(0.0, 0.1, 0.0),(0.0, 0.2, 0.0)"
            .parse()
            .unwrap();
        assert_eq!(v.values, ["(0.0, 0.1, 0.0)", "(0.0, 0.2, 0.0)"]);
        let v: Vary = "a=1, 2,3".parse().unwrap();
        assert_eq!(v.values, ["1", "2", "3"]);
        assert!("a=1,,2".parse::<Vary>().is_err());
        assert!("a".parse::<Vary>().is_err());
    }

    #[test]
    fn arguments_are_quoted_for_the_shell() {
        assert_eq!(
            shell_quote("tools.pick.friction=0.5"),
            "tools.pick.friction=0.5"
        );
        assert_eq!(
            shell_quote("time.end=Seconds(1e-3)"),
            "'time.end=Seconds(1e-3)'"
        );
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
    }
}
