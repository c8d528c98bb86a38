//! The house's shape, read from src/: no import loops between files, files and
//! functions of a size a reader can hold, and each model described in one place.
//! (docs/architecture.md states the rules; issue 29 gave them.)

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 700;
const MAX_FN_LINES: usize = 120;
const MAX_MAIN_LINES: usize = 400;
const MAX_MODEL_FILES: usize = 6;

/// Functions still over `MAX_FN_LINES` and files over `MAX_FILE_LINES`, each
/// with the size it may not grow past. The list only shrinks: an entry that
/// now fits the rule fails the test until it is removed.
const KNOWN_LONG_FNS: &[(&str, &str, usize)] = &[];
const KNOWN_LONG_FILES: &[(&str, usize)] = &[];

fn sources() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
        entries.sort_by_key(|e| e.path());
        for e in entries {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p, text));
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    walk(&root.join("src"), &mut out);
    out.into_iter()
        .map(|(p, t)| (p.strip_prefix(root).unwrap().to_path_buf(), t))
        .collect()
}

fn name(p: &Path) -> String {
    p.to_string_lossy().replace('\\', "/")
}

/// Source with comments and the contents of string and char literals blanked
/// (newlines kept), so braces and paths are code's own.
fn code_of(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = String::with_capacity(s.len());
    let mut i = 0;
    let keep_lines = |out: &mut String, t: &[u8]| {
        for &c in t {
            if c == b'\n' {
                out.push('\n');
            }
        }
    };
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let end = s[i + 2..].find("*/").map_or(b.len(), |k| i + 2 + k + 2);
            keep_lines(&mut out, &b[i..end]);
            i = end;
        } else if b[i] == b'r'
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
            && b[i + 1..].iter().take_while(|&&c| c == b'#').count() < 8
            && b.get(i + 1 + b[i + 1..].iter().take_while(|&&c| c == b'#').count()) == Some(&b'"')
        {
            let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
            let close = format!("\"{}", "#".repeat(hashes));
            let start = i + 2 + hashes;
            let end = s[start..]
                .find(&close)
                .map_or(b.len(), |k| start + k + close.len());
            out.push_str("\"\"");
            keep_lines(&mut out, &b[i..end]);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            out.push_str("\"\"");
            keep_lines(&mut out, &b[i..j.min(b.len())]);
            i = j + 1;
        } else if let Some(n) = char_literal_len(&s[i..]) {
            out.push_str("' '");
            i += n;
        } else {
            let c = s[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// The length in bytes of a char literal at the start of `s` (not a lifetime):
/// `'x'`, or an escape such as `'\n'` or `'\u{2192}'`.
fn char_literal_len(s: &str) -> Option<usize> {
    let body = s.strip_prefix('\'')?;
    let len = match body.chars().next()? {
        // The escaped character, then up to the closing quote (`\u{…}` is longest).
        '\\' => 2 + body.get(2..)?.find('\'').filter(|&k| k < 10)?,
        c => c.len_utf8(),
    };
    body[len..].starts_with('\'').then_some(len + 2)
}

/// Every function's name and its length in lines (signature to closing brace).
fn functions(code: &str) -> Vec<(String, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(k) = code[i..].find("fn ") {
        let at = i + k;
        i = at + 3;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let name: String = code[i..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body's brace: the first `{` outside parentheses and brackets, unless
        // a `;` ends a declaration first.
        let (mut j, mut depth) = (i, 0i32);
        let open = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[') => depth += 1,
                Some(b')' | b']') => depth -= 1,
                Some(b';') if depth == 0 => break None,
                Some(b'{') if depth == 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = open else { continue };
        let (mut j, mut level) = (open, 0i32);
        while j < b.len() {
            match b[j] {
                b'{' => level += 1,
                b'}' => {
                    level -= 1;
                    if level == 0 {
                        break;
                    }
                }
                _ => {}
            }
            j += 1;
        }
        let lines = code[at..j.min(code.len())].matches('\n').count() + 1;
        out.push((name, lines));
    }
    out
}

#[test]
fn files_and_functions_stay_small() {
    let mut problems = Vec::new();
    let mut seen_fns = BTreeSet::new();
    let mut seen_files = BTreeSet::new();
    for (path, text) in sources() {
        let file = name(&path);
        let lines = text.lines().count();
        let file_cap = if file == "src/main.rs" {
            MAX_MAIN_LINES
        } else {
            MAX_FILE_LINES
        };
        if lines > file_cap {
            if KNOWN_LONG_FILES.iter().any(|k| k.0 == file) {
                seen_files.insert(file.clone());
            }
            match KNOWN_LONG_FILES.iter().find(|k| k.0 == file) {
                Some(&(_, cap)) if lines <= cap => {}
                Some(&(_, cap)) => problems.push(format!("{file}: {lines} lines, grew past {cap}")),
                None => problems.push(format!("{file}: {lines} lines (at most {file_cap})")),
            }
        }
        for (f, n) in functions(&code_of(&text)) {
            if n <= MAX_FN_LINES {
                continue;
            }
            let known = KNOWN_LONG_FNS.iter().find(|k| k.0 == file && k.1 == f);
            if known.is_some() {
                seen_fns.insert((file.clone(), f.clone()));
            }
            match known {
                Some(&(_, _, cap)) if n <= cap => {}
                Some(&(_, _, cap)) => {
                    problems.push(format!("{file}: fn {f} {n} lines, grew past {cap}"))
                }
                None => problems.push(format!("{file}: fn {f} {n} lines (at most {MAX_FN_LINES})")),
            }
        }
    }
    for &(file, f, _) in KNOWN_LONG_FNS {
        if !seen_fns.contains(&(file.to_string(), f.to_string())) {
            problems.push(format!(
                "{file}: fn {f} fits now: remove it from KNOWN_LONG_FNS"
            ));
        }
    }
    for &(file, _) in KNOWN_LONG_FILES {
        if !seen_files.contains(file) {
            problems.push(format!("{file} fits now: remove it from KNOWN_LONG_FILES"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_function_measure_counts_what_it_should() {
    let src = "fn a() {\n    let s = \"}}\";\n    // }\n    let c = '}';\n    let q = '\\'';\n}\nfn b(x: [u8; 2]) -> u8 { x[0] }\ntrait T { fn c(&self); }\nfn d<'a>(x: &'a u8) -> char { '{' }\n";
    let f = functions(&code_of(src));
    let names: Vec<(&str, usize)> = f.iter().map(|(n, l)| (n.as_str(), *l)).collect();
    assert_eq!(names, [("a", 6), ("b", 1), ("d", 1)]);
}

/// The module file a `crate::…`/`super::…`/child path names, following the
/// re-exports of facade modules to the file that defines the item.
struct Modules {
    /// Module path → file.
    files: BTreeMap<Vec<String>, String>,
    /// Module path → name → the path it re-exports.
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
    /// Module path → names it defines.
    defines: BTreeMap<Vec<String>, BTreeSet<String>>,
}

fn module_path(file: &str) -> Vec<String> {
    let rel = file.trim_start_matches("src/").trim_end_matches(".rs");
    let mut v: Vec<String> = rel.split('/').map(String::from).collect();
    if v.last().is_some_and(|l| l == "mod") {
        v.pop();
    }
    if v == ["lib"] || v == ["main"] {
        v.clear();
    }
    v
}

/// `use` trees expanded into full paths: `a::{b, c::{d, e}}` → a::b, a::c::d, a::c::e.
fn expand_use(tree: &str) -> Vec<String> {
    let t: String = tree
        .replace(" as ", "@")
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    let Some(open) = t.find('{') else {
        return vec![t.split('@').next().unwrap_or(&t).to_string()];
    };
    let (prefix, inner) = (&t[..open], &t[open + 1..t.len() - 1]);
    let (mut parts, mut depth, mut cur) = (Vec::new(), 0, String::new());
    for c in inner.chars() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    parts.push(cur);
    parts
        .iter()
        .filter(|p| !p.is_empty())
        .flat_map(|p| {
            expand_use(p)
                .into_iter()
                .map(move |e| format!("{prefix}{e}"))
        })
        .collect()
}

/// `code` with its `pub use` statements blanked: a facade's re-exports are
/// not its imports (what it re-exports is resolved to the defining file).
fn without_pub_uses(code: &str) -> String {
    let mut out = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(k) = rest.find("pub use ") {
        let end = rest[k..].find(';').map_or(rest.len(), |e| k + e + 1);
        out.push_str(&rest[..k]);
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

fn use_statements(code: &str, public: bool) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("use ") {
        let before = &rest[..k];
        let start_ok = k == 0 || !rest.as_bytes()[k - 1].is_ascii_alphanumeric();
        let is_pub = before.trim_end().ends_with("pub") || before.trim_end().ends_with(')');
        let end = rest[k..].find(';').map_or(rest.len(), |e| k + e);
        if start_ok && is_pub == public {
            out.extend(expand_use(&rest[k + 4..end]));
        }
        rest = &rest[end.min(rest.len() - 1) + 1..];
    }
    out
}

impl Modules {
    fn new(sources: &[(String, String)]) -> Modules {
        let mut m = Modules {
            files: BTreeMap::new(),
            reexports: BTreeMap::new(),
            defines: BTreeMap::new(),
        };
        for (file, code) in sources {
            if file == "src/main.rs" {
                continue;
            }
            let mp = module_path(file);
            m.files.insert(mp.clone(), file.clone());
            let defs = m.defines.entry(mp.clone()).or_default();
            for kw in [
                "struct ", "enum ", "fn ", "trait ", "const ", "static ", "type ", "mod ",
            ] {
                for (k, _) in code.match_indices(kw) {
                    if k > 0 && code.as_bytes()[k - 1].is_ascii_alphanumeric() {
                        continue;
                    }
                    let n: String = code[k + kw.len()..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    defs.insert(n);
                }
            }
        }
        // Re-exports once every module is known (a facade names modules after it).
        for (file, code) in sources {
            if file == "src/main.rs" {
                continue;
            }
            let mp = module_path(file);
            for full in use_statements(code, true) {
                if let Some(abs) = m.absolute(&mp, &full) {
                    let name = abs.last().cloned().unwrap_or_default();
                    m.reexports.entry(mp.clone()).or_default().insert(name, abs);
                }
            }
        }
        m
    }

    fn absolute(&self, at: &[String], path: &str) -> Option<Vec<String>> {
        let segs: Vec<&str> = path.split("::").collect();
        let (mut base, mut rest): (Vec<String>, &[&str]) = match segs[0] {
            "crate" => (vec![], &segs[1..]),
            "self" => (at.to_vec(), &segs[1..]),
            "super" => (at.to_vec(), &segs[..]),
            first => {
                let mut child = at.to_vec();
                child.push(first.to_string());
                if !self.files.contains_key(&child) {
                    return None;
                }
                (at.to_vec(), &segs[..])
            }
        };
        while rest.first() == Some(&"super") {
            base.pop();
            rest = &rest[1..];
        }
        base.extend(rest.iter().map(|s| s.to_string()));
        Some(base)
    }

    /// The file defining what `abs` names.
    fn resolve(&self, abs: &[String], hops: usize) -> Option<String> {
        for k in (0..=abs.len()).rev() {
            let Some(file) = self.files.get(&abs[..k]) else {
                continue;
            };
            if let Some(name) = abs.get(k) {
                let defined = self
                    .defines
                    .get(&abs[..k])
                    .is_some_and(|d| d.contains(name));
                if let Some(target) = self.reexports.get(&abs[..k]).and_then(|r| r.get(name)) {
                    if !defined && hops < 8 {
                        let mut t = target.clone();
                        t.extend(abs[k + 1..].iter().cloned());
                        if let Some(f) = self.resolve(&t, hops + 1) {
                            return Some(f);
                        }
                    }
                }
            }
            return Some(file.clone());
        }
        None
    }
}

/// Code without its `#[cfg(test)] mod tests` (tests may reach anywhere).
fn without_tests(code: &str) -> &str {
    code.find("#[cfg(test)]\nmod tests")
        .map_or(code, |k| &code[..k])
}

#[test]
fn no_file_imports_a_file_that_imports_it_back() {
    let sources: Vec<(String, String)> = sources()
        .into_iter()
        .map(|(p, t)| (name(&p), without_tests(&code_of(&t)).to_string()))
        .collect();
    let m = Modules::new(&sources);
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (file, code) in &sources {
        if file == "src/main.rs" {
            continue;
        }
        let mp = module_path(file);
        let code = &without_pub_uses(code);
        let mut refs = use_statements(code, false);
        // Paths in code: crate::…, super::…, and a child module's items.
        let b = code.as_bytes();
        for (k, _) in code.match_indices("::") {
            let mut s = k;
            while s > 0
                && (b[s - 1].is_ascii_alphanumeric() || b[s - 1] == b'_' || b[s - 1] == b':')
            {
                s -= 1;
            }
            if s > 0 && b[s - 1] == b':' {
                continue;
            }
            let mut e = k + 2;
            while e < b.len() && (b[e].is_ascii_alphanumeric() || b[e] == b'_' || b[e] == b':') {
                e += 1;
            }
            let p = code[s..e].trim_end_matches(':');
            if !p.contains("::") {
                continue; // `super::{…}`: the use statement's own expansion names its parts
            }
            if p.starts_with("crate::")
                || p.starts_with("super::")
                || !p.starts_with(char::is_uppercase)
            {
                refs.push(p.to_string());
            }
        }
        for r in refs {
            let Some(abs) = m.absolute(&mp, &r) else {
                continue;
            };
            if let Some(target) = m.resolve(&abs, 0) {
                if &target != file {
                    edges.entry(file.clone()).or_default().insert(target);
                }
            }
        }
    }
    // A loop is an edge a → b with a path back from b to a.
    let reaches = |from: &str, to: &str| -> bool {
        let (mut stack, mut seen) = (vec![from.to_string()], BTreeSet::new());
        while let Some(n) = stack.pop() {
            if n == to {
                return true;
            }
            if seen.insert(n.clone()) {
                stack.extend(edges.get(&n).into_iter().flatten().cloned());
            }
        }
        false
    };
    let loops: Vec<String> = edges
        .iter()
        .flat_map(|(a, bs)| bs.iter().map(move |b| (a, b)))
        .filter(|(a, b)| reaches(b, a))
        .map(|(a, b)| format!("{a} → {b} → … → {a}"))
        .collect();
    // The finder sees the imports it should: a path's own, through re-exports.
    let modern = &edges["src/render/modern.rs"];
    for f in [
        "src/render/tet_data.rs",
        "src/render/path.rs",
        "src/gpu/target.rs",
    ] {
        assert!(modern.contains(f), "{f}: {modern:?}");
    }
    assert!(!modern.contains("src/render/mod.rs"), "{modern:?}");
    assert!(loops.is_empty(), "import loops:\n{}", loops.join("\n"));
}

#[test]
fn the_loop_finder_sees_a_loop() {
    let src = |t: &str| t.to_string();
    let sources = vec![
        (src("src/a.rs"), src("use crate::b::B;\npub struct A;")),
        (src("src/b.rs"), src("pub struct B(crate::a::A);")),
    ];
    let m = Modules::new(&sources);
    let ab = m.resolve(&m.absolute(&[String::from("a")], "crate::b::B").unwrap(), 0);
    let ba = m.resolve(&m.absolute(&[String::from("b")], "crate::a::A").unwrap(), 0);
    assert_eq!(
        (ab.as_deref(), ba.as_deref()),
        (Some("src/b.rs"), Some("src/a.rs"))
    );
}

#[test]
fn a_model_is_named_in_at_most_six_files() {
    let files: Vec<String> = sources()
        .into_iter()
        .filter(|(_, t)| code_of(t).contains("Model::"))
        .map(|(p, _)| name(&p))
        .collect();
    assert!(
        files.len() <= MAX_MODEL_FILES,
        "`Model::` in {} files: {files:?}",
        files.len()
    );
}
