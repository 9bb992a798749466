//! No import circles between modules: in either crate, a module that uses another (through a
//! `crate::` or `super::` path outside comments and test modules) must not be used back by it,
//! directly or through others. A module's use of its own parent or children does not count.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Graph = BTreeMap<String, BTreeSet<String>>;

/// Every module of the crate rooted at `root` (`a::b` for `a/b.rs` or `a/b/mod.rs`; the crate
/// root is ""), with its source up to its test module.
fn modules(root: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut folders = vec![root.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path.strip_prefix(root).unwrap().with_extension("");
            let mut parts: Vec<String> = relative
                .iter()
                .map(|p| p.to_string_lossy().into_owned())
                .collect();
            if matches!(
                parts.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                parts.pop();
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let text = text.split("#[cfg(test)]").next().unwrap().to_string();
            out.insert(parts.join("::"), text);
        }
    }
    out
}

/// The module paths `line` names from the crate root: `crate::a::b` and each entry of a
/// `crate::a::{b, c::d}` group, and `super::` paths resolved against `module`.
fn named_paths(module: &str, line: &str) -> Vec<String> {
    let parent = module.rsplit_once("::").map_or("", |(p, _)| p);
    let mut out = Vec::new();
    for (prefix, base) in [("crate::", String::new()), ("super::", parent.to_string())] {
        let mut rest = line;
        while let Some(at) = rest.find(prefix) {
            let preceded_by_ident = rest[..at]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':');
            rest = &rest[at + prefix.len()..];
            if !preceded_by_ident {
                expand(&base, rest, &mut out);
            }
        }
    }
    out
}

/// The paths of `text` (what follows a `crate::`) joined to `base`, a `{...}` group expanded.
fn expand(base: &str, text: &str, out: &mut Vec<String>) {
    let path: String = text
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
        .collect();
    let trimmed = path.trim_end_matches(':');
    let joined = [base, trimmed]
        .iter()
        .filter(|s| !s.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join("::");
    out.push(joined.clone());
    let after = &text[path.len()..];
    if path.ends_with("::") && after.starts_with('{') {
        let mut depth = 0;
        let mut entry_start = 1;
        for (k, c) in after.char_indices() {
            match c {
                '{' => depth += 1,
                '}' | ',' if depth == 1 => {
                    expand(&joined, after[entry_start..k].trim_start(), out);
                    entry_start = k + 1;
                    if c == '}' {
                        break;
                    }
                }
                '}' => depth -= 1,
                _ => {}
            }
        }
    }
}

/// Which modules each module uses: the longest module prefix of each path it names, other than
/// itself, its ancestors and its descendants.
fn graph(root: &Path) -> Graph {
    let modules = modules(root);
    let related = |a: &str, b: &str| {
        a == b
            || a.starts_with(&format!("{b}::"))
            || b.starts_with(&format!("{a}::"))
            || b.is_empty()
    };
    let mut g = Graph::new();
    for (module, text) in &modules {
        let uses = g.entry(module.clone()).or_default();
        for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for path in named_paths(module, line) {
                let parts: Vec<&str> = path.split("::").collect();
                let target = (1..=parts.len())
                    .rev()
                    .map(|k| parts[..k].join("::"))
                    .find(|m| modules.contains_key(m));
                if let Some(target) = target.filter(|t| !related(module, t)) {
                    uses.insert(target);
                }
            }
        }
    }
    g
}

/// The strongly connected components of more than one module (Tarjan's algorithm).
fn circles(g: &Graph) -> Vec<BTreeSet<String>> {
    struct Search<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        found: Vec<BTreeSet<String>>,
    }
    impl<'a> Search<'a> {
        fn visit(&mut self, v: &'a str) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            for w in &self.g[v] {
                if !self.index.contains_key(w.as_str()) {
                    self.visit(w);
                    let low = self.low[v].min(self.low[w.as_str()]);
                    self.low.insert(v, low);
                } else if self.stack.contains(&w.as_str()) {
                    let low = self.low[v].min(self.index[w.as_str()]);
                    self.low.insert(v, low);
                }
            }
            if self.low[v] == self.index[v] {
                let at = self.stack.iter().rposition(|&m| m == v).unwrap();
                let component: BTreeSet<String> =
                    self.stack.drain(at..).map(str::to_string).collect();
                if component.len() > 1 {
                    self.found.push(component);
                }
            }
        }
    }
    let mut search = Search {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for v in g.keys() {
        if !search.index.contains_key(v.as_str()) {
            search.visit(v);
        }
    }
    search.found
}

#[test]
fn the_application_has_no_import_circles() {
    let found = circles(&graph(Path::new("src")));
    assert!(found.is_empty(), "modules that use each other: {found:?}");
}

/// The physics crate's circles not yet undone (issue 30): the pair laws, the kinematics and
/// the dimensions use each other, and so do the tools, their elements, their thermal bodies
/// and the stages that schedule them. A module joining them, or a new circle, fails.
const PHYSICS_CIRCLES_LEFT: &[&str] = &[
    "bond_forces",
    "bond_lanes",
    "bond_moments",
    "bonds",
    "contacts",
    "dim",
    "heat",
    "heat::tool_body",
    "interaction",
    "neighbours",
    "softening",
    "stages",
    "timestep",
    "tool_elements",
    "tool_geometry",
    "tools",
    "walls",
    "wear::elements",
];

#[test]
fn the_physics_crate_has_no_new_import_circles() {
    let found = circles(&graph(Path::new("systems/src")));
    let left: BTreeSet<String> = PHYSICS_CIRCLES_LEFT.iter().map(|s| s.to_string()).collect();
    for circle in &found {
        assert!(circle.is_subset(&left), "a new import circle: {circle:?}");
    }
}

#[test]
fn a_circle_is_found() {
    let mut g = Graph::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        g.entry(a.into()).or_default().insert(b.into());
        g.entry(b.into()).or_default();
    }
    let found = circles(&g);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0], ["a", "b", "c"].map(String::from).into());
    let text = "use crate::scene::{tool_frame::ToolFrame, setup::{a, b}};";
    let mut named = named_paths("run::output", text);
    named.sort();
    assert!(
        named.contains(&"scene::tool_frame::ToolFrame".to_string()),
        "{named:?}"
    );
    assert!(named.contains(&"scene::setup::a".to_string()), "{named:?}");
    assert!(named_paths("wear::zone", "use super::remesh::x;").contains(&"wear::remesh::x".into()));
}
