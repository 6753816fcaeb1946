//! The module layering written at the top of `src/lib.rs`: every `crate::` path in `src/` points
//! to a module of a lower layer or of the same one, and soil and fluid never name each other.
//! Comments (doc links included) do not count.

use std::collections::BTreeSet;
use std::path::Path;

/// Layers bottom to top, as `src/lib.rs` states them.
const LAYERS: &[&[&str]] = &[
    &["kernel", "linsolve", "scene", "checkpoint"],
    &["particles", "neighbours"],
    &["boundary"],
    &["soil", "fluid"],
    &["coupling"],
    &["integrate"],
    &["output", "run", "stability"],
    &["validation", "bench"],
    &["main"],
];

/// Modules of one layer that must not import each other.
const SIBLINGS_APART: &[(&str, &str)] = &[("soil", "fluid")];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level module a source file belongs to (`src/soil/mod.rs` → `soil`) and how many
/// modules below the crate root the file's own module sits (`src/soil/material.rs` → 2).
fn module_of(path: &Path, src: &Path) -> (String, usize) {
    let rel = path.strip_prefix(src).unwrap();
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let depth = parts.len() - usize::from(parts.last().is_some_and(|f| f == "mod.rs"));
    (parts[0].trim_end_matches(".rs").to_string(), depth)
}

/// The source text without comments and string literals (each replaced by a space), so that
/// a path inside either does not count.
fn code_only(text: &str) -> String {
    let (mut out, mut chars) = (String::new(), text.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, chars.peek()) {
            ('/', Some('/')) => {
                chars.by_ref().take_while(|&c| c != '\n').for_each(drop);
                out.push('\n');
            }
            ('/', Some('*')) => {
                let mut last = ' ';
                for c in chars.by_ref() {
                    if last == '*' && c == '/' {
                        break;
                    }
                    last = c;
                }
                out.push(' ');
            }
            ('\'', Some('"' | '\\')) => {
                // a char literal of a double quote, '"' or '\"', is not a string's start
                let literal: String = chars.clone().take(3).collect();
                let length = ["\"'", "\\\"'"].iter().find(|l| literal.starts_with(**l));
                let length = length.map_or(0, |l| l.chars().count());
                chars.by_ref().take(length).for_each(drop);
                out.push(' ');
            }
            ('"', _) => {
                let mut escaped = false;
                for c in chars.by_ref() {
                    if c == '"' && !escaped {
                        break;
                    }
                    escaped = c == '\\' && !escaped;
                }
                out.push(' ');
            }
            _ => out.push(c),
        }
    }
    out
}

/// The top-level modules a file `depth` modules below the crate root names through `crate::`
/// or through `super::` paths that climb to the root; comments and strings left out. A
/// `super::` path read from an inline module (`mod tests`) climbs one level less, so a name it
/// yields that is not a top-level module is a submodule and does not count.
fn imports(text: &str, depth: usize) -> BTreeSet<String> {
    let code = code_only(text);
    let mut out = paths_after(&code, "crate::");
    let root_super = format!("{}::", vec!["super"; depth].join("::"));
    let is_module = |m: &String| LAYERS.iter().any(|l| l.contains(&m.as_str()));
    out.extend(
        paths_after(&code, &root_super)
            .into_iter()
            .filter(is_module),
    );
    out.remove("");
    out
}

/// The first segment of every path that follows `prefix` (groups `{a, b::c}` give each head).
fn paths_after(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = code;
    while let Some(k) = rest.find(prefix) {
        rest = rest[k + prefix.len()..].trim_start();
        if let Some(group) = rest.strip_prefix('{') {
            out.extend(group_heads(group));
        } else {
            out.insert(ident(rest));
        }
    }
    out
}

fn ident(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The first path segment of each item of a `{a::x, b::{y, z}}` group (depth one only).
fn group_heads(group: &str) -> Vec<String> {
    let (mut heads, mut depth, mut item_start) = (Vec::new(), 0, true);
    for (i, c) in group.char_indices() {
        if item_start && !c.is_whitespace() {
            heads.push(ident(&group[i..]));
            item_start = false;
        }
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => break,
            '}' => depth -= 1,
            ',' if depth == 0 => item_start = true,
            _ => {}
        }
    }
    heads
}

/// Every import of `module` (a file `depth` modules below the root) that breaks the layering,
/// as "module → target".
fn violations(module: &str, depth: usize, text: &str) -> Vec<String> {
    let Some(own) = layer(module) else {
        return vec![format!("{module}: not in any layer of LAYERS")];
    };
    let mut bad = Vec::new();
    for target in imports(text, depth) {
        let apart = SIBLINGS_APART
            .iter()
            .any(|&(a, b)| (a, b) == (module, &target) || (b, a) == (module, &target));
        match layer(&target) {
            Some(l) if l <= own && !apart => {}
            _ => bad.push(format!("{module} → {target}")),
        }
    }
    bad
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn imports_point_down_or_within_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut bad = Vec::new();
    for path in files {
        let (module, depth) = module_of(&path, &src);
        if module == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for v in violations(&module, depth, &text) {
            bad.push(format!("{}: {v}", path.display()));
        }
    }
    assert!(
        bad.is_empty(),
        "imports against the layering:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_checker_sees_an_upward_import_and_a_sibling_import() {
    let upward = "use crate::integrate::Simulation;\n";
    assert_eq!(violations("fluid", 1, upward), ["fluid → integrate"]);
    let grouped = "use crate::{kernel::Kernel, output::{plot, vtk}};\n";
    assert_eq!(violations("particles", 1, grouped), ["particles → output"]);
    let wrapped = "use crate::{\n    kernel::Kernel,\n    integrate::Simulation,\n};\n";
    assert_eq!(violations("fluid", 1, wrapped), ["fluid → integrate"]);
    let sibling = "let m = crate::soil::MaterialModel::from_spec(spec);\n";
    assert_eq!(violations("fluid", 1, sibling), ["fluid → soil"]);
    let climbing = "use super::super::run::Summary;\nuse super::free_surface;\n";
    assert_eq!(violations("fluid", 2, climbing), ["fluid → run"]);
    assert_eq!(violations("fluid", 1, "use super::run;\n"), ["fluid → run"]);
    let hidden = "/// See [`crate::integrate`].\nuse crate::kernel::Kernel; // crate::run\n\
                  /* crate::output */ let s = \"crate::bench // \\\" crate::run\";\n";
    assert!(violations("fluid", 1, hidden).is_empty());
    let after_quote_char = "let q = ('\"', '\\\"', 'a');\nuse crate::run::Summary; // '\"'\n";
    assert_eq!(violations("fluid", 1, after_quote_char), ["fluid → run"]);
    let lifetime = "fn f<'a>(x: &'a str) -> &'a str { crate::bench::go(x) }\n";
    assert_eq!(violations("fluid", 1, lifetime), ["fluid → bench"]);
    let other_chars = "let s = ('\\\\', '\\'', b'\"', \"crate::run\");\n";
    assert!(violations("fluid", 1, other_chars).is_empty());
    assert!(violations("output", 1, "use crate::soil::invariants;\n").is_empty());
}

#[test]
fn the_layering_is_the_one_lib_rs_states() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let stated: String = LAYERS
        .iter()
        .map(|l| l.join(" · "))
        .collect::<Vec<_>>()
        .join(" → ");
    assert!(
        lib.contains(&stated),
        "src/lib.rs should state the layering `{stated}`"
    );
}
