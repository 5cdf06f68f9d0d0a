//! The crate's structure, checked against the code: the module layers of
//! `docs/ARCHITECTURE.md` (every `crate::` path outside the test modules, each root
//! re-export traced to its module) and the length of every function.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Graph = BTreeMap<String, BTreeSet<String>>;

/// The source with line comments and a trailing `#[cfg(test)] mod tests` cut.
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| match l.trim_start().starts_with("//") {
            true => "",
            false => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The first identifier of each item of the `{...}` group that `s` opens.
fn group_heads(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut heads) = (0usize, 1, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' | ',' if depth == 1 => {
                heads.push(ident(s[start..].trim_start()));
                start = i + 1;
                if c == '}' {
                    break;
                }
            }
            '}' => depth -= 1,
            _ => {}
        }
    }
    heads.into_iter().filter(|h| !h.is_empty()).collect()
}

/// The names `crate::` reaches from `code`: modules, and root re-exports.
fn crate_names(code: &str) -> Vec<&str> {
    let mut names = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        match rest.starts_with('{') {
            true => names.extend(group_heads(rest)),
            false => names.push(ident(rest)),
        }
    }
    names
}

/// Each name the crate root re-exports (`pub use module::{..}`), with its module.
fn reexports(lib: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for stmt in code_of(lib).split(';') {
        let Some(path) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let module = ident(path).to_owned();
        let rest = &path[module.len()..].trim_start_matches("::");
        let names = match rest.starts_with('{') {
            true => group_heads(rest),
            false => vec![rest.rsplit("::").next().unwrap_or(rest)],
        };
        for n in names {
            out.insert(n.to_owned(), module.clone());
        }
    }
    out
}

/// The module of the crate that each file of `src` belongs to, and what it imports.
fn code_graph(src: &Path) -> Graph {
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("src/lib.rs");
    let roots = reexports(&lib);
    let mut graph = Graph::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("src") {
            let path = entry.expect("src entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let rel = path.strip_prefix(src).expect("under src");
            let first = rel.components().next().expect("a file");
            let module = first
                .as_os_str()
                .to_string_lossy()
                .trim_end_matches(".rs")
                .to_owned();
            if path.extension().is_none_or(|e| e != "rs")
                || ["lib", "structure"].contains(&&*module)
            {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("a source file");
            let imports = graph.entry(module.clone()).or_default();
            for name in crate_names(&code_of(&text)) {
                let target = roots.get(name).cloned().unwrap_or_else(|| name.to_owned());
                if target != module {
                    imports.insert(target);
                }
            }
        }
    }
    graph
}

/// The list of `docs/ARCHITECTURE.md`'s block under "## Modules", in layer order:
/// `module: import, import`.
fn documented(doc: &str) -> Vec<(String, BTreeSet<String>)> {
    let section = doc
        .split("\n## Modules\n")
        .nth(1)
        .expect("a `## Modules` section");
    let block = section.split("```").nth(1).expect("a code block in it");
    block
        .lines()
        .filter_map(|l| l.split_once(':'))
        .map(|(m, imports)| {
            let set = imports
                .split(',')
                .map(|s| s.trim().to_owned())
                .filter(|s| !s.is_empty() && s != "-")
                .collect();
            (m.trim().to_owned(), set)
        })
        .collect()
}

/// The documented list for `graph`, to paste where they differ.
fn render(graph: &Graph, order: &[String]) -> String {
    let mut out = String::new();
    for m in order
        .iter()
        .chain(graph.keys().filter(|k| !order.contains(k)))
    {
        if let Some(imports) = graph.get(m) {
            let list: Vec<&str> = imports.iter().map(String::as_str).collect();
            let list = if list.is_empty() {
                "-".to_owned()
            } else {
                list.join(", ")
            };
            out.push_str(&format!("{m}: {list}\n"));
        }
    }
    out
}

#[test]
fn each_module_imports_only_what_the_architecture_lists_and_only_layers_before_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let graph = code_graph(&root.join("src"));
    let doc = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).expect("the page");
    let listed = documented(&doc);
    let order: Vec<String> = listed.iter().map(|(m, _)| m.clone()).collect();
    let listed_graph: Graph = listed.iter().cloned().collect();
    assert_eq!(
        listed_graph,
        graph,
        "docs/ARCHITECTURE.md's module list differs from the code's imports; the code's:\n{}",
        render(&graph, &order)
    );
    for (k, (module, imports)) in listed.iter().enumerate() {
        for import in imports {
            assert!(
                order[..k].contains(import),
                "{module} imports {import}, which is not in a layer before it"
            );
        }
    }
}

#[test]
fn the_import_reader_sees_groups_reexports_and_skips_comments_and_tests() {
    let code = code_of(
        "use crate::pass::{Blend, Op};\nuse crate::{rules::{Rules, Read}, Error};\n\
         // crate::gpu in a comment\nlet x = crate::limits::MAX;\n#[cfg(test)]\nmod tests {\n\
         use crate::noise::Noise;\n}\n",
    );
    assert_eq!(crate_names(&code), ["pass", "rules", "Error", "limits"]);
    let roots = reexports("pub use error::{Error, Result};\npub use fixed::FixedPoint;\n");
    assert_eq!(roots.get("Error").map(String::as_str), Some("error"));
    assert_eq!(roots.get("FixedPoint").map(String::as_str), Some("fixed"));
}

/// The longest a function of `src/` may be, in lines from its `fn` to its closing
/// brace.
const MAX_FUNCTION_LINES: usize = 120;

/// `text` with the contents of string and char literals and of comments blanked
/// (newlines kept), so that braces in them are not counted.
fn blank_literals(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let keep = |out: &mut String, c: u8| out.push(if c == b'\n' { '\n' } else { ' ' });
    while i < b.len() {
        let rest = &text[i..];
        if rest.starts_with("//") {
            let end = rest.find('\n').unwrap_or(rest.len());
            out.push_str(&" ".repeat(end));
            i += end;
        } else if rest.starts_with("/*") {
            let end = rest.find("*/").map_or(rest.len(), |e| e + 2);
            rest[..end].bytes().for_each(|c| keep(&mut out, c));
            i += end;
        } else if rest.starts_with("r#\"") || rest.starts_with("r\"") {
            let hashes = rest[1..].bytes().take_while(|&c| c == b'#').count();
            let close = format!("\"{}", "#".repeat(hashes));
            let open = 2 + hashes;
            let end = rest[open..]
                .find(&close)
                .map_or(rest.len(), |e| open + e + close.len());
            rest[..end].bytes().for_each(|c| keep(&mut out, c));
            i += end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(b.len());
            text[i..end].bytes().for_each(|c| keep(&mut out, c));
            i = end;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}'), or a lifetime.
            let lit = match rest.get(1..).and_then(|r| r.find('\'')) {
                Some(e) if e <= 10 && (e == 1 || rest.as_bytes()[1] == b'\\') => e + 2,
                _ => 1,
            };
            rest[..lit].bytes().for_each(|c| keep(&mut out, c));
            i += lit;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Each function of `text`: its name, first line (from 1) and length in lines.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code = blank_literals(text);
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some(k) = words.iter().position(|w| *w == "fn") else {
            continue;
        };
        let qualifiers = [
            "pub",
            "pub(crate)",
            "pub(super)",
            "const",
            "unsafe",
            "async",
            "extern",
        ];
        if k + 1 >= words.len() || !words[..k].iter().all(|w| qualifiers.contains(w)) {
            continue;
        }
        let name = ident(words[k + 1]).to_owned();
        let mut depth = 0i64;
        for (n, l) in lines[start..].iter().enumerate() {
            if depth == 0 && l.trim_end().ends_with(';') && !l.contains('{') {
                break; // a declaration without a body
            }
            depth += l.matches('{').count() as i64 - l.matches('}').count() as i64;
            if depth == 0 && l.contains('}') {
                out.push((name, start + 1, n + 1));
                break;
            }
        }
    }
    out
}

#[test]
fn no_function_of_src_is_longer_than_the_limit() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut long = Vec::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("src") {
            let path = entry.expect("src entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).expect("a source file");
                for (name, line, n) in functions(&text) {
                    if n > MAX_FUNCTION_LINES {
                        long.push(format!("{}:{line} {name}: {n} lines", path.display()));
                    }
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_function_reader_counts_bodies_and_skips_braces_in_literals() {
    let text = "pub(crate) fn a() {\n    let s = \"}}\";\n    let c = '}';\n    // }\n}\n\
                fn b<'a>(x: &'a str) -> &'a str {\n    x\n}\nfn c();\n";
    let f = functions(text);
    assert_eq!(f, [("a".to_owned(), 1, 5), ("b".to_owned(), 6, 3)]);
    assert_eq!(blank_literals("r#\"{\"#{").matches('{').count(), 1);
}
