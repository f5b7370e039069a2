//! The `#import` expander of the shader builder.
//!
//! WGSL has no module system that naga and every wgpu backend accept, so passes share code
//! through a preprocessor kept deliberately small: the only directive is a line
//! `#import NAME` (leading and trailing blanks allowed). Its rules:
//!
//! - the line is replaced by the text of the file NAME resolves to, itself expanded, so
//!   imports nest;
//! - each file enters an assembled source at most once: a later import of a file already in
//!   it (directly or through another import, under any name resolving to the same file)
//!   expands to nothing, so two shared files may both import `common`, and a cycle ends;
//! - any other line starting with `#` is an error (WGSL itself never starts a line with
//!   `#`), and so is an import the resolver does not know.
//!
//! Each expanded file is preceded by a comment naming it, so a WGSL error's line can be
//! traced back to its file.

use std::collections::HashSet;

/// Looks an import up: the file's stem (what "at most once" counts) and its text; or why
/// there is no such file.
pub(super) type Resolver<'a> = dyn Fn(&str) -> Result<(&'a str, &'a str), String> + 'a;

/// `source` (the file `origin`) with every `#import` expanded; the error names the file and
/// line of the offending directive.
pub(super) fn expand<'a>(origin: &str, source: &str, resolve: &Resolver<'a>) -> Result<String, String> {
    let mut out = String::with_capacity(source.len());
    let mut seen = HashSet::new();
    expand_into(origin, source, resolve, &mut seen, &mut out)?;
    Ok(out)
}

fn expand_into<'a>(
    origin: &str,
    source: &str,
    resolve: &Resolver<'a>,
    seen: &mut HashSet<&'a str>,
    out: &mut String,
) -> Result<(), String> {
    for (number, line) in source.lines().enumerate() {
        let directive = line.trim();
        if !directive.starts_with('#') {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let at = || format!("line {} of {origin}", number + 1);
        let name = match directive.split_whitespace().collect::<Vec<_>>()[..] {
            ["#import", name] => name,
            _ => return Err(format!("{}: '{directive}' is not '#import NAME'", at())),
        };
        let (file, text) = resolve(name).map_err(|why| format!("{}: #import {name}: {why}", at()))?;
        if seen.insert(file) {
            out.push_str(&format!("// ---- #import {name}: shaders/shared/{file}.wgsl ----\n"));
            expand_into(&format!("shared/{file}.wgsl"), text, resolve, seen, out)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A resolver over in-memory files; `alias` resolves to `b`.
    fn files<'a>(table: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Result<(&'a str, &'a str), String> + 'a {
        move |name: &str| {
            let name = if name == "alias" { "b" } else { name };
            table.iter().find(|(n, _)| *n == name).copied().ok_or_else(|| format!("no file {name}"))
        }
    }

    fn code_lines(s: &str) -> Vec<&str> {
        s.lines().filter(|l| !l.starts_with("// ----")).collect()
    }

    #[test]
    fn nested_imports_expand_once_each() {
        let table = [("a", "#import b\nfn a() {}"), ("b", "fn b() {}"), ("c", "#import a\n#import b\nfn c() {}")];
        let resolve = files(&table);
        let out = expand("pass", "#import c\n  #import alias  \n#import a\nfn main() {}", &resolve).unwrap();
        assert_eq!(code_lines(&out), ["fn b() {}", "fn a() {}", "fn c() {}", "fn main() {}"]);
        assert!(out.contains("// ---- #import c: shaders/shared/c.wgsl ----"), "{out}");
    }

    #[test]
    fn a_cycle_ends() {
        let table = [("a", "#import b\nfn a() {}"), ("b", "#import a\nfn b() {}")];
        let resolve = files(&table);
        let out = expand("pass", "#import a", &resolve).unwrap();
        assert_eq!(code_lines(&out), ["fn b() {}", "fn a() {}"]);
    }

    #[test]
    fn unknown_import_names_file_line_and_import() {
        let table = [("a", "fn a() {}\n#import nope")];
        let resolve = files(&table);
        let err = expand("pass", "#import a", &resolve).unwrap_err();
        assert_eq!(err, "line 2 of shared/a.wgsl: #import nope: no file nope");
    }

    #[test]
    fn other_directives_are_refused() {
        let resolve = files(&[]);
        for bad in ["#include a", "#import", "#import a b", "# import a"] {
            let err = expand("pass", bad, &resolve).unwrap_err();
            assert!(err.starts_with("line 1 of pass: "), "{bad}: {err}");
        }
    }
}
