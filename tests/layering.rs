//! The floors of `src/lib.rs` hold: every `crate::` path in `src/` names a module on the
//! same floor or below (`powder::LAYERS`), so the folders form no import cycle and no lower
//! floor reaches up. Reads the sources as text; no build of the paths is needed.

use std::path::{Path, PathBuf};

/// The top-level modules a file's `crate::` paths name: `crate::a::b` gives `a`, and
/// `crate::{a, b::c}` gives `a` and `b`. `crate::Error` and `crate::Result` are the error
/// module's. Comments are dropped first, so doc links do not count.
fn imported_modules(source: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in source.lines().enumerate() {
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let names: Vec<String> = if let Some(group) = after.strip_prefix('{') {
                let mut depth = 0;
                let end = group
                    .char_indices()
                    .find(|&(_, c)| {
                        depth += match c {
                            '{' => 1,
                            '}' => -1,
                            _ => 0,
                        };
                        depth < 0
                    })
                    .map_or(group.len(), |(k, _)| k);
                let mut names = Vec::new();
                let mut depth = 0;
                let mut start = 0;
                for (k, c) in group[..end].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            names.push(first_ident(&group[start..k]));
                            start = k + 1;
                        }
                        _ => {}
                    }
                }
                names.push(first_ident(&group[start..end]));
                names
            } else {
                vec![first_ident(after)]
            };
            out.extend(names.into_iter().filter(|s| !s.is_empty()).map(|s| (n + 1, s)));
            rest = after;
        }
    }
    out
}

fn first_ident(s: &str) -> String {
    s.trim_start().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn floor(module: &str) -> Option<usize> {
    let module = match module {
        "Error" | "Result" => "error",
        m => m,
    };
    powder::LAYERS.iter().position(|&m| m == module)
}

#[test]
fn the_parser_reads_single_and_grouped_paths() {
    let src = "use crate::record::{A, B};\nuse crate::{Error, scene::{self, X}};\n// crate::cli in a comment\nlet x = crate::solver::open(k);";
    let got: Vec<String> = imported_modules(src).into_iter().map(|(_, m)| m).collect();
    assert_eq!(got, ["record", "Error", "scene", "solver"]);
}

#[test]
fn every_import_points_down() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut upward = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if top == "lib" || top == "main" {
            continue;
        }
        let Some(own) = floor(&top) else {
            upward.push(format!("src/{}: module `{top}` is not in powder::LAYERS (src/lib.rs): give it a floor", rel.display()));
            continue;
        };
        for (line, m) in imported_modules(&std::fs::read_to_string(file).unwrap()) {
            match floor(&m) {
                Some(f) if f <= own => {}
                Some(_) => upward.push(format!("src/{}:{line}: `{top}` imports `{m}`, a higher floor", rel.display())),
                None => upward.push(format!("src/{}:{line}: `crate::{m}` is not a module of powder::LAYERS", rel.display())),
            }
        }
    }
    assert!(upward.is_empty(), "imports that point up the floors of src/lib.rs:\n{}", upward.join("\n"));
}
