//! Fuzzing the scene reader: shipped scenes with a number swapped for an extreme one (anywhere,
//! or in the `heat` and `wear` sections), a character deleted or inserted, or a line dropped or
//! doubled are read (and, when small, built with their physics) without a panic and within
//! seconds: every one is accepted or refused with an error that names the file. Tool material
//! files are mutated the same way under a small heated, wearing scene. The cases are checked in
//! parallel; their number follows `PROPTEST_CASES` (default 160 scenes, a third as many tool
//! materials), the seed `ROCKCUT_FUZZ_SEED`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rayon::prelude::*;

use rockcut::scene::checks::specimen_estimate;
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;

/// Every shipped and test scene with its text.
fn scenes() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for dir in ["scenes", "tests/scenes"] {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).unwrap();
            out.push((p, text));
        }
    }
    out
}

const EXTREMES: [&str; 12] = [
    "0",
    "-1",
    "1e300",
    "-1e300",
    "NaN",
    "inf",
    "-inf",
    "1e-300",
    "18446744073709551615",
    "0.5",
    "1e9",
    "-0.0",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// The k-th number (mod the count) becomes one of [`EXTREMES`].
    Number(usize, usize),
    /// The same among the numbers of the `heat` and `wear` sections (anywhere without them).
    PhysicsNumber(usize, usize),
    DeleteChar(usize),
    InsertChar(usize, char),
    DropLine(usize),
    DoubleLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => (any::<usize>(), 0..EXTREMES.len()).prop_map(|(k, v)| Mutation::Number(k, v)),
        2 => (any::<usize>(), 0..EXTREMES.len()).prop_map(|(k, v)| Mutation::PhysicsNumber(k, v)),
        1 => any::<usize>().prop_map(Mutation::DeleteChar),
        1 => (any::<usize>(), prop::sample::select(vec![',', '(', ')', '[', ']', ':', '"', '-', '9']))
            .prop_map(|(p, c)| Mutation::InsertChar(p, c)),
        1 => any::<usize>().prop_map(Mutation::DropLine),
        1 => any::<usize>().prop_map(Mutation::DoubleLine),
    ]
}

/// Byte ranges of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
        if starts {
            let begin = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'.' || bytes[i] == b'-')
            {
                i += 1;
            }
            out.push((begin, i));
        } else {
            i += 1;
        }
    }
    out
}

/// The byte range of the section `key` (as `heat:`) from its key to its closing parenthesis.
fn section_span(text: &str, key: &str) -> Option<(usize, usize)> {
    let start = text.find(&format!("\n    {key}"))?;
    let open = start + text[start..].find('(')?;
    let mut depth = 0;
    for (i, c) in text[open..].char_indices() {
        match c {
            '(' => depth += 1,
            ')' if depth == 1 => return Some((start, open + i + 1)),
            ')' => depth -= 1,
            _ => {}
        }
    }
    None
}

fn char_boundary(text: &str, at: usize) -> usize {
    (0..=at.min(text.len()))
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0)
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut t = text.to_owned();
    match *m {
        Mutation::Number(k, v) | Mutation::PhysicsNumber(k, v) => {
            let mut found = numbers(text);
            let sections: Vec<(usize, usize)> = ["heat:", "wear:"]
                .iter()
                .filter_map(|key| section_span(text, key))
                .collect();
            if matches!(m, Mutation::PhysicsNumber(..)) && !sections.is_empty() {
                found.retain(|&(a, _)| sections.iter().any(|&(from, to)| (from..to).contains(&a)));
            }
            if let Some(&(a, b)) = found.get(k % found.len().max(1)) {
                t.replace_range(a..b, EXTREMES[v]);
            }
        }
        Mutation::DeleteChar(p) => {
            let at = char_boundary(&t, p % t.len().max(1));
            if at < t.len() {
                t.remove(at);
            }
        }
        Mutation::InsertChar(p, c) => {
            let at = char_boundary(&t, p % (t.len() + 1));
            t.insert(at, c);
        }
        Mutation::DropLine(l) | Mutation::DoubleLine(l) => {
            let mut lines: Vec<&str> = text.lines().collect();
            let k = l % lines.len().max(1);
            if matches!(m, Mutation::DropLine(_)) {
                lines.remove(k);
            } else {
                lines.insert(k, lines[k]);
            }
            t = lines.join("\n");
        }
    }
    t
}

/// The first line that differs, as `line N: "text"`.
fn first_changed_line(a: &str, b: &str) -> String {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    let k = (0..la.len().max(lb.len()))
        .find(|&k| la.get(k) != lb.get(k))
        .unwrap_or(0);
    format!("line {}: {:?}", k + 1, lb.get(k).copied().unwrap_or(""))
}

/// Small scenes are also built with their physics (packed, bonded, placed, heat and wear
/// plugins made), as `run` builds them before its first step; large ones only read.
const PREPARE_UP_TO: f64 = 4000.0;

fn read_and_prepare(path: &Path, text: String) -> Result<(), String> {
    let file = SceneFile::parse(path, text).map_err(|e| e.to_string())?;
    let s = &file.scene;
    let particles: f64 = s
        .specimens
        .iter()
        .map(|sp| specimen_estimate(s.dimension, &sp.shape.0, &sp.packing).particles)
        .sum();
    if particles <= PREPARE_UP_TO {
        ready(&file).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A fixed seed, so that every run (and CI) tries the same cases; `ROCKCUT_FUZZ_SEED=N` tries
/// others.
fn rng() -> TestRng {
    match std::env::var("ROCKCUT_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        Some(seed) => {
            let mut bytes = [0u8; 32];
            bytes[..8].copy_from_slice(&seed.to_le_bytes());
            TestRng::from_seed(RngAlgorithm::ChaCha, &bytes)
        }
        None => TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    }
}

/// The case's failure, if any: a panic, a read that took over 30 s, or an error that does not
/// name the file.
fn check_case(path: &Path, text: &str, m: &Mutation) -> Option<String> {
    let mutated = apply(text, m);
    let change = first_changed_line(text, &mutated);
    let place = format!("{}: {change}", path.display());
    failure(place, || read_and_prepare(path, mutated))
}

/// What went wrong in `build`, if anything, with `place` in front.
fn failure(place: String, build: impl FnOnce() -> Result<(), String>) -> Option<String> {
    let started = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(build));
    let took = started.elapsed();
    match outcome {
        Err(_) => Some(format!("{place} panicked")),
        _ if took >= Duration::from_secs(30) => Some(format!("{place} took {took:?}")),
        Ok(Err(e)) if !e.contains(".ron") => Some(format!("{place}: {e}")),
        Ok(_) => None,
    }
}

/// The shipped tool material files with their texts.
fn tool_materials() -> Vec<(PathBuf, String)> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir("scenes/materials/tools")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// The small heated, wearing pick whose pick takes its heat and wear data from a copy of a tool
/// material file mutated by `m`, built with its physics in a folder of its own.
fn check_tool_material_case(material: &Path, text: &str, m: &Mutation) -> Option<String> {
    let mutated = apply(text, m);
    let place = format!(
        "{}: {}",
        material.display(),
        first_changed_line(text, &mutated)
    );
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("scene.ron");
    let scene = include_str!("scenes/small_pick_wear_2d.ron")
        .replace("../../scenes/materials/tools/copper.ron", "tool.ron");
    std::fs::write(&scene_path, scene).unwrap();
    std::fs::write(dir.path().join("tool.ron"), mutated).unwrap();
    failure(place, || {
        let file = SceneFile::load(&scene_path).map_err(|e| e.to_string())?;
        ready(&file).map(|_| ()).map_err(|e| e.to_string())
    })
}

/// `count` cases drawn in order from the seeded generator, each a text of `texts` and a
/// mutation.
fn draw(texts: usize, count: usize) -> Vec<(usize, Mutation)> {
    let mut runner = TestRunner::new_with_rng(Config::default(), rng());
    let strategy = (0..texts, mutation());
    (0..count)
        .map(|_| strategy.new_tree(&mut runner).unwrap().current())
        .collect()
}

/// `PROPTEST_CASES`, or `default`.
fn case_count(default: usize) -> usize {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Worker threads of a test's own: a case waiting on its own parallel loops (packing) could
/// otherwise be kept waiting by the other test's cases, and its time would be theirs.
fn own_pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().build().unwrap()
}

/// The cases are drawn in order from the seeded generator and checked in parallel.
#[test]
fn no_mutated_scene_panics_or_hangs() {
    let scenes = scenes();
    let cases = draw(scenes.len(), case_count(160));
    let failures: Vec<String> = own_pool().install(|| {
        cases
            .par_iter()
            .filter_map(|(k, m)| check_case(&scenes[*k].0, &scenes[*k].1, m))
            .collect()
    });
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn no_mutated_tool_material_panics_or_hangs() {
    let materials = tool_materials();
    let cases = draw(materials.len(), case_count(160) / 3);
    let failures: Vec<String> = own_pool().install(|| {
        cases
            .par_iter()
            .filter_map(|(k, m)| check_tool_material_case(&materials[*k].0, &materials[*k].1, m))
            .collect()
    });
    assert!(failures.is_empty(), "{failures:#?}");
}
