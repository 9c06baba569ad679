//! The layering docs/architecture.md describes, checked on the source: no file under `src/`
//! over 1,000 lines before its `#[cfg(test)]` module, no function over 150 lines, no two
//! files that import each other (directly or through a circle), `unsafe` only in `src/jit/`
//! and the SIMD contact kernels, no `String` error type below the command line, and a thin
//! `main.rs`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 1000;
const MAX_FN_LINES: usize = 150;
const MAX_MAIN_LINES: usize = 300;

/// Every `.rs` file under `src/`, with its module path (`["sim", "engine"]`; `lib.rs` is `[]`).
fn sources() -> Vec<(Vec<String>, PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("src is readable") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(&root).expect("under src");
                let mut module: Vec<String> = rel
                    .with_extension("")
                    .iter()
                    .map(|s| s.to_string_lossy().into_owned())
                    .collect();
                if module.last().is_some_and(|m| m == "mod" || m == "lib") {
                    module.pop();
                }
                let text = std::fs::read_to_string(&path).expect("a readable source");
                out.push((module, path, text));
            }
        }
    }
    out.sort_by(|a, b| a.1.cmp(&b.1));
    out
}

fn is_main(path: &Path) -> bool {
    path.file_name().is_some_and(|f| f == "main.rs")
        && path.parent().is_some_and(|p| p.ends_with("src"))
}

/// The text before the first `#[cfg(test)]` line, and the rest.
fn split_tests(text: &str) -> (&str, &str) {
    match text.find("\n#[cfg(test)]") {
        Some(i) => text.split_at(i + 1),
        None => (text, ""),
    }
}

/// Code with comments and string contents blanked out, line structure kept.
fn code_only(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let (mut in_str, mut in_line, mut in_block) = (false, false, 0usize);
    while let Some(c) = chars.next() {
        if c == '\n' {
            in_line = false;
            out.push('\n');
            continue;
        }
        if in_line {
            continue;
        }
        if in_block > 0 {
            if c == '*' && chars.peek() == Some(&'/') {
                chars.next();
                in_block -= 1;
            }
            continue;
        }
        if in_str {
            if c == '\\' {
                if chars.peek() != Some(&'\n') {
                    chars.next();
                }
            } else if c == '"' {
                in_str = false;
                out.push('"');
            }
            continue;
        }
        match c {
            '/' if chars.peek() == Some(&'/') => in_line = true,
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                in_block += 1;
            }
            '"' => {
                in_str = true;
                out.push('"');
            }
            // A char literal: skip it whole so that '"' or '{' does not count.
            '\'' => {
                let rest: String = chars.clone().take(4).collect();
                let len = if rest.starts_with('\\') {
                    rest.find('\'').map(|i| i + 1)
                } else if rest.chars().nth(1) == Some('\'') {
                    Some(2)
                } else {
                    None
                };
                match len {
                    Some(n) => {
                        for _ in 0..n {
                            chars.next();
                        }
                        out.push_str("' '");
                    }
                    None => out.push('\''), // a lifetime
                }
            }
            _ => out.push(c),
        }
    }
    out
}

#[test]
fn no_source_file_is_over_1000_lines_before_its_tests() {
    let long: Vec<String> = sources()
        .iter()
        .filter_map(|(_, path, text)| {
            let n = split_tests(text).0.lines().count();
            (n > MAX_FILE_LINES).then(|| format!("{} ({n} lines)", path.display()))
        })
        .collect();
    assert!(long.is_empty(), "split these files: {long:#?}");
}

#[test]
fn no_function_is_over_150_lines() {
    let mut long = Vec::new();
    for (_, path, text) in sources() {
        let code = code_only(&text);
        let lines: Vec<&str> = code.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let t = line.trim_start();
            let head = t
                .trim_start_matches("pub ")
                .trim_start_matches("pub(crate) ")
                .trim_start_matches("pub(super) ")
                .trim_start_matches("const ")
                .trim_start_matches("unsafe ")
                .trim_start_matches("extern \"C\" ")
                .trim_start_matches("extern \"\" ");
            if !head.starts_with("fn ") || t.ends_with(';') {
                continue;
            }
            // rustfmt closes a function at its own indentation.
            let indent = &line[..line.len() - t.len()];
            let close = format!("{indent}}}");
            if let Some(end) = lines[i + 1..].iter().position(|l| *l == close) {
                let n = end + 2;
                if n > MAX_FN_LINES {
                    let name: String = head[3..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    long.push(format!("{}:{} `{name}` ({n} lines)", path.display(), i + 1));
                }
            }
        }
    }
    assert!(long.is_empty(), "split these functions: {long:#?}");
}

/// `use` trees expanded to paths: `a::{b, c::{d, e}}` gives a::b, a::c::d, a::c::e.
fn expand(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if let Some(open) = tree.find('{') {
        let head: Vec<String> = tree[..open]
            .trim_end_matches(':')
            .split("::")
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().to_string())
            .collect();
        let mut base = prefix.to_vec();
        base.extend(head);
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let (mut depth, mut start) = (0, 0);
        for (i, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&base, &inner[start..i], out);
                    start = i + 1;
                }
                _ => {}
            }
        }
        expand(&base, &inner[start..], out);
    } else if !tree.is_empty() {
        let name = tree.split(" as ").next().unwrap_or(tree);
        let mut p = prefix.to_vec();
        p.extend(
            name.split("::")
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty()),
        );
        out.push(p);
    }
}

/// The paths a piece of code names: `use` items and inline `crate::`/`super::`/`self::` paths,
/// and paths through the submodules `subs` that the file declares.
fn paths_in(code: &str, subs: &BTreeSet<String>) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // `use` items are expanded; the rest of the code is scanned for inline paths.
    let mut rest_of_code = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        rest_of_code.push_str(&rest[..i]);
        let after = &rest[i + 4..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            rest_of_code.push_str("use ");
            rest = after;
            continue;
        }
        match after.find(';') {
            Some(end) => {
                expand(&[], &after[..end], &mut out);
                rest = &after[end + 1..];
            }
            None => rest = after,
        }
    }
    rest_of_code.push_str(rest);
    let tokens: Vec<&str> = rest_of_code
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
        .filter(|t| t.contains("::") && !t.ends_with(':'))
        .collect();
    for t in tokens {
        let segs: Vec<String> = t
            .split("::")
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        if let Some(first) = segs.first()
            && (first == "crate" || first == "super" || first == "self" || subs.contains(first))
        {
            out.push(segs);
        }
    }
    out
}

/// The file a path resolves to, from the module `module` (the longest prefix that is a file).
fn resolve(
    module: &[String],
    path: &[String],
    files: &BTreeMap<Vec<String>, PathBuf>,
    subs: &BTreeSet<String>,
) -> Option<Vec<String>> {
    let first = path.first()?;
    let (mut base, rest): (Vec<String>, &[String]) = match first.as_str() {
        "crate" => (vec![], &path[1..]),
        "self" => (module.to_vec(), &path[1..]),
        "super" => {
            let mut b = module.to_vec();
            let mut r = path;
            while r.first().is_some_and(|s| s == "super") {
                b.pop();
                r = &r[1..];
            }
            (b, r)
        }
        s if subs.contains(s) => (module.to_vec(), path),
        _ => return None,
    };
    let mut best = files.contains_key(&base).then(|| base.clone());
    for s in rest {
        base.push(s.clone());
        if files.contains_key(&base) {
            best = Some(base.clone());
        } else {
            break;
        }
    }
    best
}

#[test]
fn no_two_files_import_each_other() {
    let src = sources();
    let files: BTreeMap<Vec<String>, PathBuf> = src
        .iter()
        .filter(|(_, p, _)| !is_main(p))
        .map(|(m, p, _)| (m.clone(), p.clone()))
        .collect();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (module, path, text) in &src {
        if is_main(path) {
            continue;
        }
        let code = code_only(text);
        let (body, tests) = split_tests(&code);
        let subs: BTreeSet<String> = body
            .lines()
            .filter_map(|l| {
                let t = l
                    .trim()
                    .trim_start_matches("pub ")
                    .trim_start_matches("pub(crate) ");
                t.strip_prefix("mod ")
                    .and_then(|r| r.strip_suffix(';'))
                    .map(|s| s.trim().to_string())
            })
            .collect();
        let mut targets = BTreeSet::new();
        for p in paths_in(body, &subs) {
            if let Some(t) = resolve(module, &p, &files, &subs) {
                targets.insert(t);
            }
        }
        // Inside the file's test module `super` is the file itself.
        let mut inner = module.clone();
        inner.push("tests".into());
        for p in paths_in(tests, &BTreeSet::new()) {
            if let Some(t) = resolve(&inner, &p, &files, &BTreeSet::new()) {
                targets.insert(t);
            }
        }
        targets.remove(module);
        edges.insert(module.clone(), targets);
    }
    // Tarjan's strongly connected components.
    struct State<'a> {
        edges: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        index: BTreeMap<Vec<String>, usize>,
        low: BTreeMap<Vec<String>, usize>,
        stack: Vec<Vec<String>>,
        on: BTreeSet<Vec<String>>,
        circles: Vec<Vec<Vec<String>>>,
    }
    fn visit(s: &mut State, v: &Vec<String>) {
        let n = s.index.len();
        s.index.insert(v.clone(), n);
        s.low.insert(v.clone(), n);
        s.stack.push(v.clone());
        s.on.insert(v.clone());
        for w in s.edges.get(v).cloned().unwrap_or_default() {
            if !s.index.contains_key(&w) {
                visit(s, &w);
                let lw = s.low[&w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if s.on.contains(&w) {
                let iw = s.index[&w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().expect("on the stack");
                s.on.remove(&w);
                let done = &w == v;
                comp.push(w);
                if done {
                    break;
                }
            }
            if comp.len() > 1 {
                s.circles.push(comp);
            }
        }
    }
    let mut s = State {
        edges: &edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        circles: Vec::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    let circles: Vec<String> = s
        .circles
        .iter()
        .map(|c| {
            c.iter()
                .map(|m| files[m].display().to_string())
                .collect::<Vec<_>>()
                .join(" <-> ")
        })
        .collect();
    assert!(circles.is_empty(), "import circles: {circles:#?}");
}

#[test]
fn unsafe_code_stays_in_the_jit_and_the_simd_contact_kernels() {
    let mut found = Vec::new();
    for (module, path, text) in sources() {
        let allowed = module.first().is_some_and(|m| m == "jit")
            || (module.len() == 3
                && module[0] == "mechanics"
                && module[1] == "contact"
                && ["avx2", "avx512", "intrinsics"].contains(&module[2].as_str()));
        let code = code_only(&text);
        for (i, line) in code.lines().enumerate() {
            let words: Vec<&str> = line
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .collect();
            if !words.contains(&"unsafe") {
                continue;
            }
            if !allowed {
                found.push(format!("{}:{}", path.display(), i + 1));
                continue;
            }
            // Every unsafe block (not an `unsafe fn` or `unsafe impl` declaration, which
            // document their contract with `# Safety`) has its SAFETY comment just above.
            let declares = line.contains("unsafe fn")
                || line.contains("unsafe impl")
                || line.contains("unsafe extern");
            if !declares {
                let raw: Vec<&str> = text.lines().collect();
                let above = raw[..i].iter().rev().take(6).any(|l| l.contains("SAFETY:"));
                if !above && !raw[i].contains("SAFETY:") {
                    found.push(format!("{}:{} (no SAFETY comment)", path.display(), i + 1));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "unsafe outside src/jit and the SIMD kernels, or without SAFETY: {found:#?}"
    );
}

#[test]
fn the_simulation_layers_have_no_string_error_type() {
    let mut found = Vec::new();
    for (module, path, text) in sources() {
        if !module.first().is_some_and(|m| {
            ["sim", "chemistry", "mechanics", "coupling", "dynamics"].contains(&m.as_str())
        }) {
            continue;
        }
        let code = code_only(&text);
        let (body, _) = split_tests(&code);
        for (i, line) in body.lines().enumerate() {
            let squeezed: String = line.chars().filter(|c| !c.is_whitespace()).collect();
            if squeezed.contains(",String>") && squeezed.contains("Result<")
                || squeezed.contains("Err(String")
            {
                found.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "String errors: {found:#?}");
}

#[test]
fn main_rs_is_arguments_and_dispatch() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/main.rs");
    let text = std::fs::read_to_string(path).expect("main.rs");
    let n = text.lines().count();
    assert!(
        n <= MAX_MAIN_LINES,
        "main.rs has {n} lines; move what is not arguments and dispatch into the library"
    );
    // Every path into the library goes through the commands (`polymorph::cli`).
    let code = code_only(&text);
    let foreign: Vec<&str> = code
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
        .filter(|t| {
            t.starts_with("polymorph::")
                && !t.starts_with("polymorph::cli")
                && !t.starts_with("polymorph::exit")
        })
        .collect();
    assert!(
        foreign.is_empty(),
        "main.rs reaches past the commands: {foreign:?}"
    );
    for word in ["rayon", "std::fs", "Engine"] {
        assert!(
            !code.contains(word),
            "main.rs uses `{word}`: that belongs in the library"
        );
    }
}
