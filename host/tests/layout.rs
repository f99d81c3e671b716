//! The layout of genu-host: its wings, and which way their imports point.
//!
//! # The rule
//! `host/src` is a foundation and five wings, in pipeline order:
//!
//! ```text
//! foundation (lib.rs, filter, side, test_rng) → io → contact_points → msk → device → plot
//! ```
//!
//! 1. **No arrow back up.** A module may name (in `use` items and in paths, test code included;
//!    comments and strings are not read) only its own wing, a wing before it, or the foundation;
//!    the foundation names only itself. `crate::…`, `$crate::…`, `super::…` and `self::…` paths
//!    are resolved; a path relative to the current module can only reach its own children.
//! 2. **No cycle.** The modules (each foundation module, each wing's root file, and each module
//!    directly in a wing, with everything below it) name one another without a cycle. A parent
//!    naming its own children (declaring, re-exporting) is not counted.
//! 3. **The folder list is the pipeline.** `src/` holds the foundation's files, each wing as a
//!    root file and a folder, and `bin/` (the CLI, on top of everything, not checked here).
//!
//! The checker itself is tested on small sources first, so that a rule it cannot see broken
//! does not pass for kept.
#![cfg(test)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The wings in pipeline order; a wing may import the ones before it.
const WINGS: [&str; 5] = ["io", "contact_points", "msk", "device", "plot"];

/// The foundation: modules at the crate root below every wing.
const FOUNDATION: [&str; 3] = ["filter", "side", "test_rng"];

/// The crate root's own node (lib.rs and the items it defines or re-exports).
const ROOT: &str = "crate";

/// Module → modules it names → the files that name them.
type Edges = BTreeMap<String, BTreeMap<String, BTreeSet<String>>>;

/// Source text with comments, strings and character literals blanked out (lifetimes kept).
fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    while i < c.len() {
        match c[i] {
            '/' if c.get(i + 1).copied() == Some('/') => {
                while i < c.len() && c[i] != '\n' {
                    i += 1;
                }
            }
            '/' if c.get(i + 1).copied() == Some('*') => {
                let mut depth = 0;
                while i < c.len() {
                    if c[i] == '/' && c.get(i + 1).copied() == Some('*') {
                        depth += 1;
                        i += 2;
                    } else if c[i] == '*' && c.get(i + 1).copied() == Some('/') {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
                out.push(' ');
            }
            'r' if (i == 0 || !ident(c[i - 1]))
                && matches!(c.get(i + 1).copied(), Some('"' | '#'))
                && c[i + 1..].iter().find(|&&h| h != '#') == Some(&'"') =>
            {
                let hashes = c[i + 1..].iter().take_while(|&&h| h == '#').count();
                i += 2 + hashes;
                while i < c.len() {
                    if c[i] == '"'
                        && c[i + 1..]
                            .iter()
                            .take(hashes)
                            .filter(|&&h| h == '#')
                            .count()
                            == hashes
                    {
                        i += 1 + hashes;
                        break;
                    }
                    i += 1;
                }
                out.push_str("\"\"");
            }
            '"' => {
                i += 1;
                while i < c.len() && c[i] != '"' {
                    i += if c[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            '\'' if c.get(i + 1).copied() == Some('\\') => {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push_str("' '");
            }
            '\'' if c.get(i + 2).copied() == Some('\'') => {
                i += 3;
                out.push_str("' '");
            }
            ch => {
                out.push(ch);
                i += 1;
            }
        }
    }
    out
}

/// Identifiers, `::` and single punctuation characters.
fn tokens(code: &str) -> Vec<String> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_alphanumeric() || c[i] == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(c[start..i].iter().collect());
        } else if c[i] == ':' && c.get(i + 1) == Some(&':') {
            out.push("::".to_owned());
            i += 2;
        } else {
            if !c[i].is_whitespace() {
                out.push(c[i].to_string());
            }
            i += 1;
        }
    }
    out
}

fn is_ident(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
}

/// The paths of a use tree (or a plain path) starting at `toks[i]`, braces expanded; the index
/// after it.
fn use_tree(toks: &[String], mut i: usize, prefix: &[String]) -> (Vec<Vec<String>>, usize) {
    let mut path = prefix.to_vec();
    while i < toks.len() {
        let t = toks[i].as_str();
        if t == "{" {
            i += 1;
            let mut all = Vec::new();
            while i < toks.len() && toks[i] != "}" {
                let (sub, next) = use_tree(toks, i, &path);
                all.extend(sub);
                i = next;
                if toks.get(i).is_some_and(|t| t == ",") {
                    i += 1;
                }
            }
            return (all, i + 1);
        }
        if !(is_ident(t) || t == "*") {
            break;
        }
        path.push(t.to_owned());
        i += 1;
        if toks.get(i).is_some_and(|t| t == "as") {
            i += 2;
        }
        let continues = toks.get(i).is_some_and(|t| t == "::")
            && toks
                .get(i + 1)
                .is_some_and(|n| n == "{" || n == "*" || is_ident(n));
        if !continues {
            break;
        }
        i += 1;
    }
    (vec![path], i)
}

/// The module path (below the crate root) of a source file of `src`.
fn module_path(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts == ["lib"] {
        parts.clear();
    }
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Every absolute module path (below the crate root) that `text`, the source of the module at
/// `module`, names through `crate::`, `$crate::`, `super::` or `self::`.
fn named_paths(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let toks = tokens(&code_only(text));
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut pending: Option<String> = None;
    let mut out = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        let t = toks[i].as_str();
        if t == "mod" && toks.get(i + 2).is_some_and(|b| b == "{") {
            pending = Some(toks[i + 1].clone());
            i += 2;
            continue;
        }
        match t {
            "{" => {
                depth += 1;
                if let Some(name) = pending.take() {
                    inline.push((name, depth));
                }
            }
            "}" => {
                if inline.last().is_some_and(|(_, d)| *d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
            }
            "crate" | "super" | "self"
                if toks.get(i + 1).is_some_and(|n| n == "::")
                    && (i == 0 || toks[i - 1] != "::") =>
            {
                let (paths, next) = use_tree(&toks, i, &[]);
                let here: Vec<String> = module
                    .iter()
                    .cloned()
                    .chain(inline.iter().map(|(n, _)| n.clone()))
                    .collect();
                for p in paths {
                    let resolved = if p[0] == "crate" {
                        p[1..].to_vec()
                    } else {
                        let mut base = here.clone();
                        let mut k = 0;
                        while k < p.len() && (p[k] == "super" || p[k] == "self") {
                            if p[k] == "super" {
                                base.pop();
                            }
                            k += 1;
                        }
                        base.extend_from_slice(&p[k..]);
                        base
                    };
                    out.push(resolved);
                }
                i = next;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// The layout of a source tree: which module names exist as files.
struct Tree {
    modules: BTreeSet<Vec<String>>,
}

impl Tree {
    fn from_files(src: &Path, files: &[PathBuf]) -> Self {
        Self {
            modules: files.iter().map(|f| module_path(src, f)).collect(),
        }
    }

    /// The node a module path belongs to: a foundation module, a wing's root or one of a
    /// wing's modules (with everything below it), or the crate root.
    fn node(&self, path: &[String]) -> String {
        match path {
            [] => ROOT.to_owned(),
            [wing, module, ..]
                if WINGS.contains(&wing.as_str())
                    && self.modules.contains(&vec![wing.clone(), module.clone()]) =>
            {
                format!("{wing}::{module}")
            }
            [wing, ..] if WINGS.contains(&wing.as_str()) => wing.clone(),
            [m, ..] if FOUNDATION.contains(&m.as_str()) => m.clone(),
            _ => ROOT.to_owned(),
        }
    }
}

/// Rank in the pipeline: 0 for the foundation, 1 + the wing's index for a wing.
fn rank(node: &str) -> usize {
    let wing = node.split("::").next().unwrap_or(node);
    WINGS.iter().position(|w| *w == wing).map_or(0, |k| k + 1)
}

/// The import graph (node → node → the files that name it) and the rule-1 violations.
fn graph(tree: &Tree, sources: &[(Vec<String>, String, String)]) -> (Edges, Vec<String>) {
    let mut edges: Edges = BTreeMap::new();
    let mut upward = Vec::new();
    for (module, name, text) in sources {
        let from = tree.node(module);
        for path in named_paths(text, module) {
            let to = tree.node(&path);
            if rank(&to) > rank(&from) {
                upward.push(format!(
                    "{name} ({from}, wing rank {}) names crate::{} ({to}, rank {})",
                    rank(&from),
                    path.join("::"),
                    rank(&to)
                ));
            }
            // A parent declaring or re-exporting its own children is not an import.
            let own_child = from == ROOT || to.starts_with(&format!("{from}::"));
            if to != from && !own_child {
                edges
                    .entry(from.clone())
                    .or_default()
                    .entry(to)
                    .or_default()
                    .insert(name.clone());
            }
        }
    }
    (edges, upward)
}

/// One cycle of the graph, if there is any (as the nodes along it, first repeated last).
fn cycle(edges: &Edges) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        edges: &Edges,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_owned(), 1);
        stack.push(node.to_owned());
        for next in edges.get(node).into_iter().flat_map(BTreeMap::keys) {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|n| n == next).unwrap_or(0);
                    let mut found = stack[start..].to_vec();
                    found.push(next.clone());
                    return Some(found);
                }
                0 => {
                    if let Some(found) = visit(next, edges, state, stack) {
                        return Some(found);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in edges.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0
            && let Some(found) = visit(node, edges, &mut state, &mut Vec::new())
        {
            return Some(found);
        }
    }
    None
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Checks a set of in-memory sources (module path, text) the way the real tree is checked.
fn check(files: &[(&str, &str)]) -> (Vec<String>, Option<Vec<String>>) {
    let src = Path::new("/src");
    let paths: Vec<PathBuf> = files.iter().map(|(f, _)| src.join(f)).collect();
    let tree = Tree::from_files(src, &paths);
    let sources: Vec<_> = files
        .iter()
        .zip(&paths)
        .map(|((f, text), p)| (module_path(src, p), (*f).to_owned(), (*text).to_owned()))
        .collect();
    let (edges, upward) = graph(&tree, &sources);
    (upward, cycle(&edges))
}

#[test]
fn the_checker_sees_arrows_up_and_cycles_and_nothing_else() {
    // Down the pipeline, into the foundation, within a wing: all allowed.
    let (up, cyc) = check(&[
        ("io.rs", "pub mod c3d; pub mod trial; pub use c3d::read;"),
        (
            "io/c3d.rs",
            "use crate::io::trial::{Trial, Markers};\nuse crate::{Side, filter::low_pass};",
        ),
        ("io/trial.rs", "mod plate; pub use plate::Plate;"),
        ("io/trial/plate.rs", "use super::super::c3d as _;"),
        ("msk.rs", "pub mod leg;"),
        ("msk/leg.rs", "fn f() { let _ = crate::io::c3d::read(); }"),
        ("filter.rs", "use crate::side::Side;"),
        ("side.rs", ""),
    ]);
    assert!(up.is_empty(), "{up:?}");
    // io::trial::plate names io::c3d and io::c3d names io::trial: a cycle inside the wing.
    assert_eq!(
        cyc,
        Some(vec![
            "io::c3d".to_owned(),
            "io::trial".to_owned(),
            "io::c3d".to_owned()
        ])
    );

    // Upward, in a use group, through super, in test code, from the foundation; not in
    // comments or strings.
    let (up, cyc) = check(&[
        ("io.rs", "pub mod osim;"),
        (
            "io/osim.rs",
            "// crate::msk::x\nconst S: &str = \"crate::device::y\";\nuse crate::{msk::{model, leg}, io::osim as _};\nfn f<'a>(c: char) -> &'a str { let _ = 'x'; \"\" }",
        ),
        ("msk.rs", "pub mod model; pub mod leg;"),
        (
            "msk/model.rs",
            "#[cfg(test)] mod tests { use super::super::super::device::demo; }",
        ),
        ("msk/leg.rs", ""),
        ("device.rs", "pub mod demo;"),
        ("device/demo.rs", ""),
        ("filter.rs", "use crate::io::osim;"),
    ]);
    assert_eq!(up.len(), 4, "{up:#?}");
    assert!(
        up.iter()
            .any(|u| u.starts_with("filter.rs (filter, wing rank 0) names crate::io::osim ")),
        "{up:?}"
    );
    assert!(
        up.iter().any(|u| u.contains("names crate::msk::model ")),
        "{up:?}"
    );
    assert!(
        up.iter().any(|u| u.contains("names crate::msk::leg ")),
        "{up:?}"
    );
    assert!(
        up.iter()
            .any(|u| u.starts_with("msk/model.rs") && u.contains("crate::device::demo"))
    );
    assert!(
        !up.iter()
            .any(|u| u.contains("crate::msk::x") || u.contains("device::y"))
    );
    // filter → io::osim → msk::model → device::demo: no way back, no cycle.
    assert_eq!(cyc, None);
}

#[test]
fn host_imports_point_down_the_pipeline_without_cycles() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.retain(|f| !f.starts_with(src.join("bin")));
    files.sort();

    // Rule 3: the folder list is the pipeline.
    let mut top: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    top.sort();
    let mut expected: Vec<String> = ["lib.rs", "bin"]
        .into_iter()
        .map(str::to_owned)
        .chain(FOUNDATION.iter().map(|f| format!("{f}.rs")))
        .chain(
            WINGS
                .iter()
                .flat_map(|w| [w.to_string(), format!("{w}.rs")]),
        )
        .collect();
    expected.sort();
    assert_eq!(
        top, expected,
        "host/src holds the foundation, the wings and bin/ only"
    );

    let tree = Tree::from_files(&src, &files);
    let sources: Vec<_> = files
        .iter()
        .map(|f| {
            let name = f.strip_prefix(&src).unwrap().display().to_string();
            (
                module_path(&src, f),
                name,
                std::fs::read_to_string(f).unwrap(),
            )
        })
        .collect();
    let (edges, upward) = graph(&tree, &sources);
    assert!(
        upward.is_empty(),
        "imports from a wing later in the pipeline (arrows back up):\n{}",
        upward.join("\n")
    );
    if let Some(found) = cycle(&edges) {
        let steps: Vec<String> = found
            .windows(2)
            .map(|w| format!("{} -> {} ({:?})", w[0], w[1], edges[&w[0]][&w[1]]))
            .collect();
        panic!("import cycle:\n{}", steps.join("\n"));
    }
    // The graph is not empty: every wing but the first imports the one before it or lower.
    for wing in &WINGS[1..] {
        assert!(
            edges
                .iter()
                .any(|(from, to)| rank(from) == rank(wing)
                    && to.keys().any(|t| rank(t) < rank(wing))),
            "{wing} imports nothing below it: the checker read nothing"
        );
    }
    eprintln!(
        "layout: {} files, {} modules, {} import edges, no arrow up, no cycle",
        files.len(),
        edges
            .keys()
            .chain(edges.values().flat_map(BTreeMap::keys))
            .collect::<BTreeSet<_>>()
            .len(),
        edges.values().map(BTreeMap::len).sum::<usize>()
    );
}
