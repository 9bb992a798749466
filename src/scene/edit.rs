//! `--set PATH=VALUE`: one value of a scene changed in its RON text, so that comments, relative
//! paths and everything else in the file stay as they are (a parameter study's cases are the
//! scene file plus a list of settings).
//!
//! A path is a dotted list of steps from the top of the scene: a field of a struct
//! (`time.end`), an entry of a map (`heat.tools.pick`), or an element of a list by index
//! (`tools.0`) or by its `name` field (`tools.pick`). The value is RON text, checked when the
//! edited scene is parsed: `tools.pick.friction=0.5`, `time.end=Seconds(0.002)`. A field that
//! is absent from its struct (an optional one) is added.

use std::ops::Range;

/// One `PATH=VALUE` setting.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Setting {
    pub path: String,
    pub value: String,
}

impl std::str::FromStr for Setting {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (path, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}` is not PATH=VALUE, e.g. tools.pick.friction=0.5"))?;
        let (path, value) = (path.trim(), value.trim());
        if path.is_empty() || value.is_empty() || path.split('.').any(str::is_empty) {
            return Err(format!(
                "`{s}` is not PATH=VALUE, e.g. tools.pick.friction=0.5"
            ));
        }
        Ok(Self {
            path: path.into(),
            value: value.into(),
        })
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

/// `text` with every setting applied in turn.
pub fn apply_all(text: &str, settings: &[Setting]) -> Result<String, String> {
    settings
        .iter()
        .try_fold(text.to_owned(), |text, s| apply(&text, s))
}

/// `text` with `setting.path` replaced by (or, for an absent struct field, given) its value.
pub fn apply(text: &str, setting: &Setting) -> Result<String, String> {
    let root = Parser::new(text)
        .document()
        .map_err(|e| format!("cannot apply {setting}: the scene is not valid RON ({e})"))?;
    let steps: Vec<&str> = setting.path.split('.').collect();
    let mut node = &root;
    for (depth, step) in steps.iter().enumerate() {
        let here = steps[..depth].join(".");
        match node.child(text, step) {
            Some(child) => node = child,
            None if depth + 1 == steps.len() => {
                if let Kind::Fields { body_start, .. } = &node.kind {
                    let mut out = text.to_owned();
                    out.insert_str(*body_start, &format!("{step}: {}, ", setting.value));
                    return Ok(out);
                }
                return Err(missing(setting, &here, step, &node.keys(text)));
            }
            None => return Err(missing(setting, &here, step, &node.keys(text))),
        }
    }
    let mut out = text.to_owned();
    out.replace_range(node.span.clone(), &setting.value);
    Ok(out)
}

/// A field of the scene's top-level struct: its key, its value's bytes, and the bytes of the
/// whole `key: value,`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopLevelField {
    pub key: String,
    pub value: Range<usize>,
    pub whole: Range<usize>,
}

/// The fields of the scene's top-level struct, in the file's order.
pub fn top_level_fields(text: &str) -> Result<Vec<TopLevelField>, String> {
    let root = Parser::new(text).document()?;
    let Kind::Fields { entries, .. } = root.kind else {
        return Ok(Vec::new());
    };
    let fields = entries.into_iter().map(|(key, value)| {
        let start = text[..value.span.start]
            .rfind(key.as_str())
            .unwrap_or(value.span.start);
        let mut after = Parser::new(text);
        after.at = value.span.end;
        after.skip_blank();
        after.eat(b',');
        TopLevelField {
            key,
            whole: start..after.at,
            value: value.span,
        }
    });
    Ok(fields.collect())
}

fn missing(setting: &Setting, here: &str, step: &str, known: &[String]) -> String {
    let place = if here.is_empty() { "the scene" } else { here };
    let hint = if known.is_empty() {
        String::new()
    } else {
        format!("; it has {}", known.join(", "))
    };
    format!("cannot apply {setting}: {place} has no `{step}`{hint}")
}

/// A parsed RON value with the byte range it covers.
#[derive(Debug)]
struct Node {
    span: Range<usize>,
    kind: Kind,
}

#[derive(Debug)]
enum Kind {
    /// `Name(a: 1, b: 2)` or `(a: 1)`; `body_start` is just past the `(`.
    Fields {
        body_start: usize,
        entries: Vec<(String, Node)>,
    },
    /// `[a, b]` or `Name(a, b)`.
    Items(Vec<Node>),
    /// `{"k": v}`, keys without quotes.
    Map(Vec<(String, Node)>),
    Atom,
}

impl Node {
    fn child(&self, text: &str, step: &str) -> Option<&Node> {
        match &self.kind {
            Kind::Fields { entries, .. } | Kind::Map(entries) => {
                entries.iter().find(|(k, _)| k == step).map(|(_, v)| v)
            }
            Kind::Items(items) => match step.parse::<usize>() {
                Ok(i) => items.get(i),
                Err(_) => items.iter().find(|item| item.name(text) == Some(step)),
            },
            Kind::Atom => None,
        }
    }

    /// The `name: "…"` field of a struct, without quotes.
    fn name<'t>(&self, text: &'t str) -> Option<&'t str> {
        let Kind::Fields { entries, .. } = &self.kind else {
            return None;
        };
        let (_, v) = entries.iter().find(|(k, _)| k == "name")?;
        text[v.span.clone()]
            .strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
    }

    fn keys(&self, text: &str) -> Vec<String> {
        match &self.kind {
            Kind::Fields { entries, .. } | Kind::Map(entries) => {
                entries.iter().map(|(k, _)| format!("`{k}`")).collect()
            }
            Kind::Items(items) => items
                .iter()
                .enumerate()
                .map(|(i, item)| match item.name(text) {
                    Some(name) => format!("`{i}` (`{name}`)"),
                    None => format!("`{i}`"),
                })
                .collect(),
            Kind::Atom => Vec::new(),
        }
    }
}

/// A recursive-descent reader of the RON subset scene files use.
struct Parser<'t> {
    text: &'t str,
    bytes: &'t [u8],
    at: usize,
}

type Parsed<T> = Result<T, String>;

impl<'t> Parser<'t> {
    fn new(text: &'t str) -> Self {
        Self {
            text,
            bytes: text.as_bytes(),
            at: 0,
        }
    }

    fn document(&mut self) -> Parsed<Node> {
        self.skip_blank();
        while self.bytes[self.at..].starts_with(b"#!") {
            self.expect_until(b']')?;
            self.skip_blank();
        }
        self.value()
    }

    fn value(&mut self) -> Parsed<Node> {
        self.skip_blank();
        let start = self.at;
        match self.peek() {
            Some(b'(') => self.parens(start),
            Some(b'[') => self.list(start),
            Some(b'{') => self.map(start),
            Some(b'"') => {
                self.string()?;
                Ok(self.atom(start))
            }
            Some(_) => {
                self.word()?;
                let after_word = self.at;
                self.skip_blank();
                if self.peek() == Some(b'(') {
                    self.parens(start)
                } else {
                    self.at = after_word;
                    Ok(self.atom(start))
                }
            }
            None => Err(self.error("a value")),
        }
    }

    fn atom(&self, start: usize) -> Node {
        Node {
            span: start..self.at,
            kind: Kind::Atom,
        }
    }

    fn parens(&mut self, start: usize) -> Parsed<Node> {
        self.at += 1;
        let body_start = self.at;
        if self.named_field_follows() {
            let entries = self.entries(b')', Self::field_name)?;
            return Ok(Node {
                span: start..self.at,
                kind: Kind::Fields {
                    body_start,
                    entries,
                },
            });
        }
        self.skip_blank();
        if self.peek() == Some(b')') {
            self.at += 1;
            return Ok(Node {
                span: start..self.at,
                kind: Kind::Fields {
                    body_start,
                    entries: Vec::new(),
                },
            });
        }
        let items = self.items(b')')?;
        Ok(Node {
            span: start..self.at,
            kind: Kind::Items(items),
        })
    }

    fn list(&mut self, start: usize) -> Parsed<Node> {
        self.at += 1;
        let items = self.items(b']')?;
        Ok(Node {
            span: start..self.at,
            kind: Kind::Items(items),
        })
    }

    fn map(&mut self, start: usize) -> Parsed<Node> {
        self.at += 1;
        let entries = self.entries(b'}', Self::map_key)?;
        Ok(Node {
            span: start..self.at,
            kind: Kind::Map(entries),
        })
    }

    fn items(&mut self, close: u8) -> Parsed<Vec<Node>> {
        let mut items = Vec::new();
        loop {
            self.skip_blank();
            if self.eat(close) {
                return Ok(items);
            }
            items.push(self.value()?);
            self.separator(close)?;
        }
    }

    fn entries(
        &mut self,
        close: u8,
        key: fn(&mut Self) -> Parsed<String>,
    ) -> Parsed<Vec<(String, Node)>> {
        let mut entries = Vec::new();
        loop {
            self.skip_blank();
            if self.eat(close) {
                return Ok(entries);
            }
            let k = key(self)?;
            self.skip_blank();
            if !self.eat(b':') {
                return Err(self.error("`:`"));
            }
            entries.push((k, self.value()?));
            self.separator(close)?;
        }
    }

    fn field_name(&mut self) -> Parsed<String> {
        let start = self.at;
        self.word()?;
        Ok(self.text[start..self.at].to_owned())
    }

    fn map_key(&mut self) -> Parsed<String> {
        let start = self.at;
        if self.peek() == Some(b'"') {
            self.string()?;
            Ok(self.text[start + 1..self.at - 1].to_owned())
        } else {
            self.field_name()
        }
    }

    /// After a value: a `,` or the closing bracket (left for the caller).
    fn separator(&mut self, close: u8) -> Parsed<()> {
        self.skip_blank();
        if self.eat(b',') || self.peek() == Some(close) {
            Ok(())
        } else {
            Err(self.error(&format!("`,` or `{}`", close as char)))
        }
    }

    /// Whether `ident :` follows (a struct body), without moving.
    fn named_field_follows(&mut self) -> bool {
        let saved = self.at;
        self.skip_blank();
        let named = self.word().is_ok() && {
            self.skip_blank();
            self.peek() == Some(b':')
        };
        self.at = saved;
        named
    }

    fn word(&mut self) -> Parsed<()> {
        let start = self.at;
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() || b"()[]{},:\"/".contains(&c) {
                break;
            }
            self.at += 1;
        }
        if self.at == start {
            Err(self.error("a value"))
        } else {
            Ok(())
        }
    }

    fn string(&mut self) -> Parsed<()> {
        self.at += 1;
        while let Some(c) = self.peek() {
            self.at += 1;
            match c {
                b'\\' => self.at += 1,
                b'"' => return Ok(()),
                _ => {}
            }
        }
        Err(self.error("the end of a string"))
    }

    fn expect_until(&mut self, end: u8) -> Parsed<()> {
        match self.bytes[self.at..].iter().position(|&c| c == end) {
            Some(k) => {
                self.at += k + 1;
                Ok(())
            }
            None => Err(self.error(&format!("`{}`", end as char))),
        }
    }

    fn skip_blank(&mut self) {
        loop {
            while self.peek().is_some_and(|c| c.is_ascii_whitespace()) {
                self.at += 1;
            }
            let rest = &self.bytes[self.at..];
            if rest.starts_with(b"//") {
                self.at += rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            } else if rest.starts_with(b"/*") {
                self.at += rest
                    .windows(2)
                    .position(|w| w == b"*/")
                    .map_or(rest.len(), |k| k + 2);
            } else {
                return;
            }
        }
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        let hit = self.peek() == Some(c);
        if hit {
            self.at += 1;
        }
        hit
    }

    fn error(&self, wanted: &str) -> String {
        let line = self.text[..self.at.min(self.text.len())]
            .lines()
            .count()
            .max(1);
        format!("expected {wanted} at line {line}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"// a comment (with: parens)
Scene(
    name: "s",
    dimension: D2,
    time: (dt: Auto(safety: 0.5), end: Seconds(6.0e-3)),   /* block */
    tools: [
        (name: "pick", shape: Pick(tip_radius: 1.5e-3, attack_deg: 50.0), friction: 0.4),
        (name: "disc", friction: 0.8),
    ],
    heat: (tools: { "pick": (material: "a.ron", tip: (material: "b.ron", length: 0.012)) }),
)
"#;

    fn set(s: &str) -> Result<String, String> {
        apply(SCENE, &s.parse().unwrap())
    }

    #[test]
    fn replaces_a_field_of_a_named_list_element() {
        let out = set("tools.pick.friction=0.55").unwrap();
        assert!(
            out.contains(r#"attack_deg: 50.0), friction: 0.55)"#),
            "{out}"
        );
        assert!(out.contains(r#"(name: "disc", friction: 0.8)"#));
        assert!(out.starts_with("// a comment (with: parens)"));
    }

    #[test]
    fn reaches_into_variants_maps_and_indexed_elements() {
        assert!(set("tools.0.shape.attack_deg=40")
            .unwrap()
            .contains("attack_deg: 40)"));
        assert!(set("heat.tools.pick.tip.length=0.01")
            .unwrap()
            .contains("length: 0.01)"));
        assert!(set("time.end=Seconds(0.002)")
            .unwrap()
            .contains("end: Seconds(0.002))"));
        assert!(set("tools.1.friction=0.7")
            .unwrap()
            .contains(r#"(name: "disc", friction: 0.7)"#));
    }

    #[test]
    fn adds_an_absent_field() {
        let out = set("tools.disc.kn=1e9").unwrap();
        assert!(
            out.contains(r#"(kn: 1e9, name: "disc", friction: 0.8)"#),
            "{out}"
        );
        let out = set("gravity=(0.0, -9.81, 0.0)").unwrap();
        assert!(out.contains("Scene(gravity: (0.0, -9.81, 0.0), "), "{out}");
    }

    #[test]
    fn names_what_is_missing() {
        let e = set("tools.chisel.friction=0.5").unwrap_err();
        assert!(
            e.contains("tools has no `chisel`; it has `0` (`pick`), `1` (`disc`)"),
            "{e}"
        );
        let e = set("wear.acceleration=10").unwrap_err();
        assert!(
            e.contains("the scene has no `wear`") && e.contains("`heat`"),
            "{e}"
        );
        assert!("friction".parse::<Setting>().is_err());
        assert!("a..b=1".parse::<Setting>().is_err());
    }
}
