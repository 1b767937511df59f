//! The layers of the library: which top-level modules of `src/` each top-level module may name
//! (`crate::<module>` paths, `use crate::{a, b}` groups and `super::` chains that climb to the
//! crate root, in code, not in comments or strings), and that no command-line subcommand file
//! names another one. Adding a module to `src/` needs a row in `ALLOWED`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What a top-level module may name besides itself.
enum Allowed {
    /// Only these.
    Only(&'static [&'static str]),
    /// Anything (the command line, the top layer).
    Anything,
}

const ALLOWED: &[(&str, Allowed)] = &[
    ("error", Allowed::Only(&[])),
    ("limits", Allowed::Only(&["error"])),
    ("numerics", Allowed::Only(&["error"])),
    ("plot", Allowed::Only(&[])),
    ("io", Allowed::Only(&["error"])),
    ("muscle", Allowed::Only(&["error", "numerics"])),
    ("fit", Allowed::Only(&["error", "io", "muscle", "numerics"])),
    (
        "sim",
        Allowed::Only(&["error", "io", "limits", "muscle", "numerics", "plot"]),
    ),
    (
        "huxley",
        Allowed::Only(&["error", "fit", "io", "limits", "muscle", "numerics"]),
    ),
    (
        "opensim",
        Allowed::Only(&["error", "io", "muscle", "numerics"]),
    ),
    (
        "ocp",
        Allowed::Only(&[
            "error", "io", "limits", "muscle", "numerics", "opensim", "plot",
        ]),
    ),
    ("cli", Allowed::Anything),
];

/// Items of the crate root that are re-exports, and the module they come from.
const ROOT_REEXPORTS: &[(&str, &str)] = &[("Error", "error"), ("Result", "error")];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level modules: directories and `.rs` files directly under `src/` (but the crate
/// root files).
fn top_level_modules() -> BTreeSet<String> {
    std::fs::read_dir(src())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?.to_string();
            (p.is_dir() || p.extension().is_some_and(|e| e == "rs")).then_some(stem)
        })
        .filter(|m| m != "lib" && m != "main")
        .collect()
}

/// The module path of a file relative to `src/` (`muscle/crossbridge/mod.rs` → muscle,
/// crossbridge; `fit/lm.rs` → fit, lm).
fn module_path(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.pop() {
        let stem = last.trim_end_matches(".rs");
        if stem != "mod" {
            parts.push(stem.to_string());
        }
    }
    parts
}

/// The code with comments removed and string and character literals emptied (line breaks
/// kept).
fn code_only(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let at = |i: usize, s: &str| chars[i..].iter().take(s.len()).copied().eq(s.chars());
    while i < chars.len() {
        let c = chars[i];
        if at(i, "//") {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if at(i, "/*") {
            let mut depth = 0;
            while i < chars.len() {
                if at(i, "/*") {
                    depth += 1;
                    i += 2;
                } else if at(i, "*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if chars[i] == '\n' {
                        out.push('\n');
                    }
                    i += 1;
                }
            }
        } else if c == 'r'
            && (i == 0 || !is_ident(chars[i - 1]))
            && (at(i + 1, "\"") || at(i + 1, "#"))
        {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while j < chars.len() && chars[j] == '#' {
                hashes += 1;
                j += 1;
            }
            if j < chars.len() && chars[j] == '"' {
                let close: String = std::iter::once('"')
                    .chain(std::iter::repeat_n('#', hashes))
                    .collect();
                j += 1;
                while j < chars.len() && !at(j, &close) {
                    if chars[j] == '\n' {
                        out.push('\n');
                    }
                    j += 1;
                }
                out.push_str("\"\"");
                i = j + close.len();
            } else {
                out.push(c);
                i += 1;
            }
        } else if c == '"' {
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    i += 1;
                }
                if i < chars.len() && chars[i] == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            out.push_str("\"\"");
            i += 1;
        } else if c == '\'' {
            // A character literal ('x', '\n', '\u{..}'), or else a lifetime.
            let end = if at(i + 1, "\\") {
                (i + 3..chars.len().min(i + 12)).find(|&j| chars[j] == '\'')
            } else {
                (i + 2 < chars.len() && chars[i + 2] == '\'').then_some(i + 2)
            };
            match end {
                Some(end) => {
                    out.push_str("' '");
                    i = end + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Reads an identifier (or `*`) at `i` after whitespace; returns it and the index after it.
fn ident(chars: &[char], mut i: usize) -> Option<(String, usize)> {
    while i < chars.len() && chars[i].is_whitespace() {
        i += 1;
    }
    if i < chars.len() && chars[i] == '*' {
        return Some(("*".into(), i + 1));
    }
    let start = i;
    while i < chars.len() && is_ident(chars[i]) {
        i += 1;
    }
    (i > start).then(|| (chars[start..i].iter().collect(), i))
}

/// Index after `::` at `i` (after whitespace), if there is one.
fn path_separator(chars: &[char], mut i: usize) -> Option<usize> {
    while i < chars.len() && chars[i].is_whitespace() {
        i += 1;
    }
    (i + 1 < chars.len() && chars[i] == ':' && chars[i + 1] == ':').then_some(i + 2)
}

/// The paths named at `i` (just after `crate::` or the first `super::`): the segments that
/// follow, with a `{a, b::c}` group giving one path per item (its first segment).
fn paths_at(chars: &[char], mut i: usize) -> Vec<Vec<String>> {
    let mut prefix = Vec::new();
    loop {
        let mut j = i;
        while j < chars.len() && chars[j].is_whitespace() {
            j += 1;
        }
        if j < chars.len() && chars[j] == '{' {
            let mut paths = Vec::new();
            let mut depth = 0;
            let mut expecting = true;
            j += 1;
            while j < chars.len() {
                match chars[j] {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => expecting = true,
                    c if expecting && !c.is_whitespace() => {
                        if let Some((name, next)) = ident(chars, j) {
                            let mut path = prefix.clone();
                            path.push(name);
                            paths.push(path);
                            j = next;
                            expecting = false;
                            continue;
                        }
                        expecting = false;
                    }
                    _ => {}
                }
                j += 1;
            }
            return paths;
        }
        let Some((name, next)) = ident(chars, i) else {
            return vec![prefix];
        };
        prefix.push(name);
        match path_separator(chars, next) {
            Some(after) => i = after,
            None => return vec![prefix],
        }
    }
}

/// Spans (char indices) of inline `mod name { … }` blocks.
fn inline_modules(chars: &[char]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i + 3 < chars.len() {
        let word = chars[i..i + 3].iter().collect::<String>() == "mod"
            && (i == 0 || !is_ident(chars[i - 1]))
            && chars[i + 3].is_whitespace();
        if word {
            if let Some((_, mut j)) = ident(chars, i + 3) {
                while j < chars.len() && chars[j].is_whitespace() {
                    j += 1;
                }
                if j < chars.len() && chars[j] == '{' {
                    let mut depth = 0;
                    let start = j;
                    while j < chars.len() {
                        match chars[j] {
                            '{' => depth += 1,
                            '}' => {
                                depth -= 1;
                                if depth == 0 {
                                    break;
                                }
                            }
                            _ => {}
                        }
                        j += 1;
                    }
                    spans.push((start, j));
                }
            }
        }
        i += 1;
    }
    spans
}

/// The crate-absolute paths that the code of a file of module path `module` names through
/// `crate::` and through `super::` chains, each cut after its first two segments.
fn references(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let code = code_only(text);
    let chars: Vec<char> = code.chars().collect();
    let inline = inline_modules(&chars);
    let mut found = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let boundary = i == 0 || !(is_ident(chars[i - 1]) || chars[i - 1] == ':');
        let Some((word, next)) = boundary.then(|| ident(&chars, i)).flatten() else {
            i += 1;
            continue;
        };
        if word != "crate" && word != "super" {
            i = next;
            continue;
        }
        let Some(mut after) = path_separator(&chars, next) else {
            i = next;
            continue;
        };
        let mut base: Vec<String> = Vec::new();
        if word == "super" {
            base = module.to_vec();
            base.extend(
                inline
                    .iter()
                    .filter(|&&(start, end)| start < i && i < end)
                    .map(|_| "<inline>".to_string()),
            );
            let mut climbs = 1;
            while let Some((w, n)) = ident(&chars, after) {
                match (w == "super", path_separator(&chars, n)) {
                    (true, Some(a)) => {
                        climbs += 1;
                        after = a;
                    }
                    _ => break,
                }
            }
            if climbs > base.len() {
                i = after;
                continue;
            }
            base.truncate(base.len() - climbs);
        }
        for tail in paths_at(&chars, after) {
            let mut path = base.clone();
            path.extend(tail);
            path.truncate(2);
            if !path.is_empty() {
                found.push(path);
            }
        }
        i = after;
    }
    found
}

/// The top-level module a crate-absolute path starts in, if it names one.
fn root_module(path: &[String], modules: &BTreeSet<String>) -> Option<String> {
    let first = path.first()?;
    if modules.contains(first) {
        return Some(first.clone());
    }
    ROOT_REEXPORTS
        .iter()
        .find(|(item, _)| item == first)
        .map(|(_, module)| module.to_string())
}

struct Scan {
    /// Module → the other top-level modules it names.
    dependencies: BTreeMap<String, BTreeSet<String>>,
    /// Crate-root names that are neither a module nor a known re-export.
    unknown: Vec<String>,
    /// Subcommand file → the other subcommand files it names.
    cli_crossings: Vec<String>,
}

fn scan() -> Scan {
    let root = src();
    let modules = top_level_modules();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    let subcommands: BTreeSet<String> = files
        .iter()
        .filter_map(|f| {
            let relative = f.strip_prefix(&root).ok()?;
            let path = module_path(relative);
            (path.len() == 2 && path[0] == "cli").then(|| path[1].clone())
        })
        .collect();
    let mut scan = Scan {
        dependencies: modules
            .iter()
            .map(|m| (m.clone(), BTreeSet::new()))
            .collect(),
        unknown: Vec::new(),
        cli_crossings: Vec::new(),
    };
    for file in &files {
        let relative = file.strip_prefix(&root).unwrap();
        let path = module_path(relative);
        let Some(owner) = path.first().filter(|m| modules.contains(*m)).cloned() else {
            continue; // lib.rs, main.rs
        };
        let text = std::fs::read_to_string(file).unwrap();
        for reference in references(&text, &path) {
            match root_module(&reference, &modules) {
                Some(m) if m != owner => {
                    scan.dependencies
                        .entry(owner.clone())
                        .or_default()
                        .insert(m);
                }
                Some(_) => {}
                None if reference[0] == "*" => {}
                None => {
                    scan.unknown
                        .push(format!("{}: crate::{}", relative.display(), reference[0]))
                }
            }
            let own_subcommand = (path.len() == 2 && owner == "cli").then(|| &path[1]);
            if let (Some(own), [first, second]) = (own_subcommand, reference.as_slice()) {
                if first == "cli" && second != own && subcommands.contains(second) {
                    scan.cli_crossings
                        .push(format!("{} names cli::{second}", relative.display()));
                }
            }
        }
    }
    scan
}

#[test]
fn every_module_names_only_the_layers_below_it() {
    let scan = scan();
    let mut violations = Vec::new();
    for (module, dependencies) in &scan.dependencies {
        println!(
            "{module:>9} → {}",
            dependencies.iter().cloned().collect::<Vec<_>>().join(", ")
        );
        let Some((_, allowed)) = ALLOWED.iter().find(|(m, _)| m == module) else {
            violations.push(format!("`{module}` has no row in ALLOWED"));
            continue;
        };
        for dependency in dependencies {
            let ok = match allowed {
                Allowed::Only(list) => list.contains(&dependency.as_str()),
                Allowed::Anything => true,
            };
            if !ok {
                violations.push(format!("`{module}` must not name `{dependency}`"));
            }
        }
    }
    for (module, _) in ALLOWED {
        if !scan.dependencies.contains_key(*module) {
            violations.push(format!("ALLOWED names `{module}`, which is not in src/"));
        }
    }
    violations.extend(scan.unknown);
    assert!(violations.is_empty(), "{violations:#?}");
}

#[test]
fn no_subcommand_file_names_another() {
    let scan = scan();
    assert!(scan.cli_crossings.is_empty(), "{:#?}", scan.cli_crossings);
}

#[test]
fn the_scan_sees_paths_groups_and_climbing_supers_but_not_comments() {
    let module: Vec<String> = ["muscle", "crossbridge", "zahalak"]
        .map(String::from)
        .into();
    let names = |text: &str| -> Vec<String> {
        references(text, &module)
            .into_iter()
            .map(|p| p.join("::"))
            .collect()
    };
    assert_eq!(names("use crate::fit::fit_hill;"), ["fit::fit_hill"]);
    assert_eq!(
        names("use crate::{error::Result, fit, numerics::{dense, roots}};"),
        ["error", "fit", "numerics"]
    );
    assert_eq!(
        names("let x = crate::fit::fit_hill(&p);"),
        ["fit::fit_hill"]
    );
    assert_eq!(
        names("use super::super::super::fit::Points;"),
        ["fit::Points"]
    );
    assert_eq!(names("use super::super::rates;"), ["muscle::rates"]);
    assert!(names("// use crate::fit;\n/* crate::fit */ let s = \"crate::fit\";").is_empty());
    // Inside an inline module one `super` climbs one level less.
    assert_eq!(
        names("mod tests { use super::super::super::x; }"),
        ["muscle::x"]
    );
}

/// What each part of the optimal-control front end may name: data flow one way, problem →
/// model → transcription → backend → solution → study → report, with the status as a leaf and
/// the observer naming only it (an event reports how an attempt ended).
const OCP_ALLOWED: &[(&str, &[&str])] = &[
    ("status", &[]),
    ("observer", &["status"]),
    ("problem", &[]),
    ("model", &["problem"]),
    ("transcription", &["model", "problem"]),
    (
        "backend",
        &["model", "observer", "problem", "status", "transcription"],
    ),
    (
        "solution",
        &["backend", "problem", "status", "transcription"],
    ),
    ("diagnosis", &["problem", "transcription"]),
    (
        "study",
        &[
            "backend",
            "diagnosis",
            "model",
            "observer",
            "problem",
            "solution",
            "status",
            "transcription",
        ],
    ),
    ("report", &["model", "solution", "status", "transcription"]),
];

/// Items re-exported at `ocp`'s root, and the part they come from.
const OCP_REEXPORTS: &[(&str, &str)] = &[
    ("load", "problem"),
    ("Boundary", "problem"),
    ("Muscle", "problem"),
    ("Objective", "problem"),
    ("PeakQuantity", "problem"),
    ("Problem", "problem"),
    ("Scheme", "problem"),
    ("MuscleSolution", "solution"),
    ("Solution", "solution"),
    ("SolveStatus", "status"),
    ("solve", "study"),
    ("solve_observed", "study"),
];

#[test]
fn the_optimal_control_parts_look_only_down() {
    let root = src();
    let mut files = Vec::new();
    rust_files(&root.join("ocp"), &mut files);
    let mut violations = Vec::new();
    for file in &files {
        let relative = file.strip_prefix(&root).unwrap();
        let path = module_path(relative);
        let Some(owner) = path.get(1) else {
            continue; // ocp/mod.rs: module declarations and re-exports
        };
        let Some((_, allowed)) = OCP_ALLOWED.iter().find(|(m, _)| m == owner) else {
            violations.push(format!("ocp::{owner} has no row in OCP_ALLOWED"));
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for reference in references(&text, &path) {
            let [first, second] = reference.as_slice() else {
                continue;
            };
            if first != "ocp" {
                continue;
            }
            let part = OCP_REEXPORTS
                .iter()
                .find(|(item, _)| item == second)
                .map_or(second.as_str(), |(_, part)| part);
            if part != owner && part != "*" && !allowed.contains(&part) {
                violations.push(format!("{} names ocp::{second}", relative.display()));
            }
        }
    }
    assert!(violations.is_empty(), "{violations:#?}");
}
