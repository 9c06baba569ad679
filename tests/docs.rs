//! The docs do not lie. Every fenced code block in README.md and docs/*.md is one of:
//!
//! - a whole model (it has `time` and `domain`): it must check with no diagnostic at all, be
//!   stable and compile, as `polymorph check` would have it;
//! - a model fragment (`species c2 { ... }`, `rules { ... }`, ...): it must do the same inside
//!   a small wrapper model, one per kind of fragment ([`wrapper`]), that declares the names
//!   the docs' fragments of that kind use;
//! - command lines: every `polymorph` subcommand and option they use must exist in the built
//!   binary's `--help`, an option that takes a value must be given one and a flag none; a
//!   model file they name must check, and a sweep they show must plan;
//! - output of the program (the `polymorph check` listing, a diagnostic, a sweep's log and
//!   `collect`'s report): compared with what the program prints for the same input, by the
//!   rule written at each comparison.
//!
//! A block that is none of these fails `every_code_block_in_the_docs_is_understood`, so that a
//! new kind of block is taught to this file instead of being passed over. Inline
//! `` `polymorph ...` `` spans in the prose get the same option check as command blocks. The
//! last test runs each check on a wrong input, so that none of them can pass by accident.

mod common;

use common::binary::plain;
use common::{fresh_dir, root};
use polymorph::jit::{codegen, kernel::kernel_specs};
use polymorph::lang::check::{Options, check_file, check_source};
use polymorph::lang::diagnostics::Renderer;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Output;

// ---------------------------------------------------------------------------------------
// Reading the docs

/// One fenced code block.
struct Block {
    /// The doc, relative to the crate root (`docs/language.md`).
    file: String,
    /// The line of the opening fence, from 1.
    line: usize,
    /// What follows the opening fence (`sh`, or empty).
    info: String,
    body: String,
}

impl Block {
    fn at(&self) -> String {
        format!("{}:{}", self.file, self.line)
    }
    fn first_line(&self) -> &str {
        self.body.lines().next().unwrap_or("")
    }
}

/// README.md and every docs/*.md, in a fixed order.
fn doc_files() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| format!("docs/{}", p.file_name().unwrap().to_str().unwrap()))
        .collect();
    files.sort();
    files.insert(0, "README.md".into());
    assert!(
        files.len() >= 5 && files.iter().any(|f| f == "docs/language.md"),
        "the docs were not found: {files:?}"
    );
    files
}

fn read(file: &str) -> String {
    std::fs::read_to_string(root().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// The fenced blocks of one markdown text.
fn fences(file: &str, text: &str) -> Vec<Block> {
    let mut blocks = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let fence = line.trim_start().strip_prefix("```");
        match (&mut open, fence) {
            (None, Some(info)) => {
                open = Some(Block {
                    file: file.into(),
                    line: i + 1,
                    info: info.trim().into(),
                    body: String::new(),
                });
            }
            (Some(_), Some(rest)) => {
                assert!(
                    rest.trim().is_empty(),
                    "{file}:{}: a fence opens inside a block",
                    i + 1
                );
                blocks.push(open.take().unwrap());
            }
            (Some(b), None) => {
                b.body.push_str(line);
                b.body.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "{file}: a code block is not closed");
    blocks
}

fn all_blocks() -> Vec<Block> {
    let blocks: Vec<Block> = doc_files()
        .iter()
        .flat_map(|f| fences(f, &read(f)))
        .collect();
    assert!(
        blocks.len() >= 20,
        "only {} code blocks found",
        blocks.len()
    );
    blocks
}

/// What a block is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// A whole model: it has `time` and `domain`.
    Model,
    /// Model text without `time` or without `domain`.
    Fragment,
    /// Shell command lines, or a command's synopsis.
    Commands,
    /// What `polymorph check` prints for a valid model (starts `model      NAME (PATH)`).
    CheckListing,
    /// A rendered diagnostic (starts with its code, `pm::...`).
    Diagnostic,
    /// The first lines of a sweep run's log (`run_NNNN (...): starting ...`).
    SweepLog,
    /// `collect`'s report on standard error (`N runs: ...`).
    CollectReport,
    /// A drawing (info string `text`): docs/architecture.md's pipeline.
    Diagram,
    /// `collect`'s warning about a damaged summary.csv.
    CollectWarning,
}

fn classify(b: &Block) -> Option<Kind> {
    if b.info == "text" {
        return Some(Kind::Diagram);
    }
    let first = b.first_line();
    if first.starts_with("pm::") {
        return Some(Kind::Diagnostic);
    }
    if is_listing_header(first) {
        return Some(Kind::CheckListing);
    }
    if first.starts_with("run_") && first.contains("): starting (seed ") {
        return Some(Kind::SweepLog);
    }
    if first
        .split_once(" runs: ")
        .is_some_and(|(n, _)| n.parse::<u64>().is_ok())
    {
        return Some(Kind::CollectReport);
    }
    if first.starts_with("warning: ") && first.contains("summary.csv line ") {
        return Some(Kind::CollectWarning);
    }
    if let Some(items) = items(&b.body) {
        let has = |k: &str| items.iter().any(|(kw, _)| kw == k);
        return Some(if has("time") && has("domain") {
            Kind::Model
        } else {
            Kind::Fragment
        });
    }
    if matches!(b.info.as_str(), "sh" | "console" | "bash")
        || command_lines(b).is_ok_and(|l| !l.is_empty())
    {
        return Some(Kind::Commands);
    }
    None
}

fn blocks_of(kind: Kind) -> Vec<Block> {
    let v: Vec<Block> = all_blocks()
        .into_iter()
        .filter(|b| classify(b) == Some(kind))
        .collect();
    assert!(!v.is_empty(), "no {kind:?} block in the docs");
    v
}

// ---------------------------------------------------------------------------------------
// Models and fragments

/// The words that begin a top-level item of a `.pm` file (`cell` for `cell types`).
const TOP_LEVEL: &[&str] = polymorph::lang::parse::BLOCK_KEYWORDS;

/// Items that a model may have at most once: a block with two of one of these shows
/// alternatives (`time { ... end ... }` and `time { ... steps ... }`), each checked alone.
const ONCE: &[&str] = &[
    "model",
    "time",
    "domain",
    "tissue",
    "cell types",
    "cells",
    "rules",
    "contact",
    "mechanics",
    "numerics",
    "output",
];

/// Splits model text into its top-level items, `(keyword, text)`, or `None` if it is not
/// model text (a line outside every item that is not blank or a comment). An item starts on a
/// line that begins, outside braces, with a top-level keyword; the docs write each item so.
fn items(text: &str) -> Option<Vec<(String, String)>> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut depth = 0i64;
    for line in text.lines() {
        let code = line.split("//").next().unwrap();
        let word = code
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .next()
            .unwrap();
        if depth == 0 && TOP_LEVEL.contains(&word) {
            let keyword = if word == "cell" {
                if !code
                    .trim_start_matches("cell")
                    .trim_start()
                    .starts_with("types")
                {
                    return None;
                }
                "cell types"
            } else {
                word
            };
            out.push((keyword.into(), String::new()));
        } else if out.is_empty() && !code.trim().is_empty() {
            return None;
        }
        if let Some((_, t)) = out.last_mut() {
            t.push_str(line);
            t.push('\n');
        }
        depth += code.matches('{').count() as i64 - code.matches('}').count() as i64;
    }
    (!out.is_empty() && depth == 0).then_some(out)
}

const TIME: &str = "time { dt = 1e-4; end = 10; frames = 100 }\n";
const DOMAIN: &str = "domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }\n";

/// The keywords [`wrapper`] has a wrapper for; every one must be used by some fragment.
const WRAPPED: &[&str] = &[
    "model",
    "param",
    "time",
    "domain",
    "tissue",
    "cell types",
    "cells",
    "kinetic",
    "species",
    "state",
    "rules",
    "contact",
    "event",
    "mechanics",
    "numerics",
    "output",
];

/// The rest of a model around a fragment, by the fragment's first keyword: the `time` and
/// `domain` every model needs, less the one the fragment gives, and a declaration of every
/// name the docs' fragments of that kind use without declaring it. The fragment comes first
/// in the file (a `model` line must).
fn wrapper(keyword: &str) -> Option<String> {
    let both = format!("{TIME}{DOMAIN}");
    Some(match keyword {
        // `model NAME`, params, the cell types, `cells` (its attributes are its own), contact
        // rules (which read only `a.type`, `b.type`), mechanics: nothing else is named.
        "model" | "param" | "cell types" | "cells" | "contact" | "mechanics" => both,
        "time" => DOMAIN.into(),
        "domain" => TIME.into(),
        // The default domain holds every generated tissue the docs show; `load` is relative
        // to models/, where the wrapped model is placed.
        "tissue" => both,
        // `kinetic k4 { inside = 0.5 * cell.area + cell.motility }`.
        "kinetic" => format!("{both}cells {{ motility = 1 }}\n"),
        // `reaction = -k2 * c2` (language.md §3.8, README.md).
        "species" => format!("{both}kinetic k2 = 0.1\n"),
        // language.md §3.16: a state that reads the species `s` and the state `repressor`.
        "state" => {
            format!("{both}species s {{ diffusivity = 1 }}\nstate repressor {{ initial = 1 }}\n")
        }
        // `rules` read c1, c2 and the type `differentiated` (language.md §3.9).
        "rules" => format!(
            "{both}cell types {{ founder, growing, differentiated }}\n\
             species c1 {{ diffusivity = 1 }}\nspecies c2 {{ diffusivity = 1 }}\n"
        ),
        // `event boost when ... { set k = 3 }`.
        "event" => format!("{both}param k = 1\n"),
        // A species, so that there is chemistry for the schemes to step (the stability
        // numbers use them); `chemistry_dt = 1e-3` is 10 mechanics steps, which divide the
        // 1000 between frames.
        "numerics" => format!("{both}species c {{ diffusivity = 1 }}\n"),
        // `output { every = 1000; cells = [area, type, c1, c2]; grid = [c1, c2] }`: 100000
        // steps make 100 frames of 1000.
        "output" => {
            format!("{both}species c1 {{ diffusivity = 1 }}\nspecies c2 {{ diffusivity = 1 }}\n")
        }
        _ => return None,
    })
}

/// Checks model text as `polymorph check` does: no diagnostic (error or warning), stable, and
/// the kernels compile. `file` places it (files it loads are relative to its folder).
fn check_model(text: &str, file: &Path) -> Result<polymorph::ir::ModelIr, String> {
    let shown = file.display().to_string();
    let checked = check_source(text, file, &Options::default());
    if !checked.diagnostics.is_empty() {
        return Err(Renderer::plain().render_all(&checked.diagnostics, &shown, text));
    }
    let ir = checked.ir.ok_or("no diagnostic, but no IR")?;
    let (summary, stable) = polymorph::report::summary(&ir, text, &shown);
    if !stable {
        return Err(format!("not stable:\n{summary}"));
    }
    codegen::compile(&ir.arena, &kernel_specs(&ir))
        .map_err(|e| format!("the kernels do not compile: {e:?}"))?;
    Ok(ir)
}

/// The models a fragment block is checked as: `(fragment, model text, keyword of its
/// wrapper)`.
fn fragment_models(b: &Block) -> Result<Vec<(String, String, String)>, String> {
    let items = items(&b.body).ok_or("not model text")?;
    let alternatives = ONCE
        .iter()
        .any(|k| items.iter().filter(|(kw, _)| kw == k).count() > 1);
    let parts: Vec<(String, String)> = if alternatives {
        items
    } else {
        vec![(items[0].0.clone(), b.body.clone())]
    };
    parts
        .into_iter()
        .map(|(kw, text)| {
            let w = wrapper(&kw).ok_or_else(|| format!("no wrapper for a `{kw}` fragment"))?;
            Ok((text.trim().to_string(), format!("{text}\n{w}"), kw))
        })
        .collect()
}

/// Checks a fragment block; returns the wrapper keywords it used.
fn check_fragment(b: &Block) -> Result<Vec<String>, String> {
    let file = root().join("models/fragment_from_the_docs.pm");
    let mut used = Vec::new();
    for (what, model, kw) in fragment_models(b)? {
        check_model(&model, &file)
            .map_err(|e| format!("`{what}`, in the model\n{model}\ngives\n{e}"))?;
        used.push(kw);
    }
    Ok(used)
}

// ---------------------------------------------------------------------------------------
// The binary

fn polymorph(args: &[&str], dir: &Path) -> Output {
    plain()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// One option of a subcommand, from its `--help`.
#[derive(Debug)]
struct Opt {
    long: String,
    short: Option<String>,
    /// Whether it takes a value (`--seed <SEED>`), or is a flag.
    takes_value: bool,
    /// The values it accepts, where `--help` lists them ("Possible values").
    choices: Vec<String>,
}

/// A subcommand's interface, from its `--help`.
#[derive(Debug)]
struct Help {
    options: Vec<Opt>,
    /// How many positional arguments it takes at most.
    positionals: usize,
}

/// Every subcommand's `--help`, parsed.
fn helps() -> BTreeMap<String, Help> {
    let top = text(&polymorph(&["--help"], root()).stdout);
    let subs: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .map(String::from)
        .collect();
    assert!(
        subs.len() >= 5 && subs.iter().any(|s| s == "run"),
        "no subcommands in `polymorph --help`:\n{top}"
    );
    subs.into_iter()
        .map(|s| {
            let o = polymorph(&[&s, "--help"], root());
            assert!(o.status.success(), "polymorph {s} --help");
            let h = parse_help(&text(&o.stdout));
            assert!(
                h.options.iter().any(|o| o.long == "help"),
                "`polymorph {s} --help` was not understood: {h:?}"
            );
            (s, h)
        })
        .collect()
}

fn parse_help(help: &str) -> Help {
    let usage = help
        .lines()
        .find_map(|l| l.strip_prefix("Usage: "))
        .unwrap_or_else(|| panic!("no usage line in\n{help}"));
    let positionals = usage
        .split_whitespace()
        .skip(2)
        .filter(|w| *w != "[OPTIONS]")
        .count();
    let mut options: Vec<Opt> = Vec::new();
    let mut in_choices = false;
    for line in help.lines() {
        let t = line.trim_start();
        if t.starts_with("Possible values:") {
            in_choices = true;
            continue;
        }
        if in_choices {
            if let Some(choice) = t.strip_prefix("- ") {
                let name = choice.split(':').next().unwrap().trim();
                options.last_mut().unwrap().choices.push(name.into());
                continue;
            }
            if t.is_empty() {
                continue;
            }
            in_choices = false;
        }
        if !t.starts_with('-') || t.starts_with("- ") {
            continue;
        }
        let mut words = t.split_whitespace().peekable();
        let mut short = None;
        if let Some(w) = words.peek()
            && !w.starts_with("--")
        {
            short = Some(w.trim_end_matches(',').to_string());
            words.next();
        }
        let Some(long) = words.next().and_then(|w| w.strip_prefix("--")) else {
            continue;
        };
        let takes_value = words.peek().is_some_and(|w| w.starts_with('<'));
        options.push(Opt {
            long: long.into(),
            short,
            takes_value,
            choices: Vec::new(),
        });
    }
    Help {
        options,
        positionals,
    }
}

// ---------------------------------------------------------------------------------------
// Command lines

/// A `polymorph` command line from the docs.
#[derive(Debug)]
struct Cmd {
    at: String,
    /// The words after `polymorph`, brackets and `|` of a synopsis split off.
    words: Vec<String>,
    /// The shell comment after it, if any.
    comment: String,
    /// A mention in the prose, which may end with an option's name alone, its value left
    /// out ("as `polymorph run --resume`").
    prose: bool,
}

/// What a command-block line that is not `polymorph` runs.
enum Other {
    /// `cargo run --release --example NAME -- ARGS`: the example's own options.
    Example(String, Vec<String>),
    /// A script of the repository, run by its path.
    Script(String),
}

/// Command lines of other programs, not checked here, and why.
const OTHER_PROGRAMS: &[(&str, &str)] = &[
    // The cargo invocation of the test suite in README.md: cargo's own options.
    ("cargo test ", "cargo's options"),
    // The install command in README.md: cargo's own options.
    ("cargo install ", "cargo's options"),
    // The submission of the SLURM script in sweeps.md: SLURM's command.
    ("sbatch ", "SLURM's command"),
];

fn words(s: &str) -> Vec<String> {
    s.replace("\\|", "|")
        .replace('[', " [ ")
        .replace(']', " ] ")
        .replace('|', " | ")
        .split_whitespace()
        .map(|w| w.strip_suffix("...").unwrap_or(w))
        .filter(|w| !w.is_empty())
        .map(String::from)
        .collect()
}

/// The lines of a command block: `polymorph` commands (`cargo run --release -- ARGS` is
/// `polymorph ARGS`), other lines to check, and the other programs' lines skipped.
#[allow(clippy::type_complexity)]
fn command_lines(b: &Block) -> Result<Vec<Result<Cmd, Other>>, String> {
    let mut out: Vec<Result<Cmd, Other>> = Vec::new();
    let joined = b.body.replace("\\\n", " ");
    for (i, line) in joined.lines().enumerate() {
        let at = format!("{}:{}", b.file, b.line + 1 + i);
        // `# ...` to the end of the line is a comment, a whole line or after a command.
        let hash = if line.trim_start().starts_with('#') {
            Some(0)
        } else {
            line.find(" #")
        };
        let (code, comment) = match hash {
            Some(p) => (&line[..p], line[p..].trim_start_matches([' ', '#'])),
            None => (line, ""),
        };
        let code = code.trim();
        if code.is_empty() {
            continue;
        }
        let cmd = |rest: &str| Cmd {
            at: at.clone(),
            words: words(rest),
            comment: comment.into(),
            prose: false,
        };
        if let Some(rest) = code.strip_prefix("polymorph ") {
            out.push(Ok(cmd(rest)));
        } else if let Some(rest) = code.strip_prefix("cargo run --release -- ") {
            out.push(Ok(cmd(rest)));
        } else if let Some(rest) = code.strip_prefix("cargo run --release --example ") {
            let (name, args) = rest.split_once(" -- ").unwrap_or((rest, ""));
            out.push(Err(Other::Example(name.trim().into(), words(args))));
        } else if code.starts_with('[') || code.starts_with("--") {
            // A synopsis continued on the next line.
            match out.last_mut() {
                Some(Ok(c)) => c.words.extend(words(code)),
                _ => return Err(format!("{at}: `{code}` continues no command")),
            }
        } else if OTHER_PROGRAMS.iter().any(|(p, _)| code.starts_with(p)) {
            // Not polymorph's: see OTHER_PROGRAMS.
        } else if let Some(script) = code.split_whitespace().next()
            && script.contains('/')
            && script.ends_with(".sh")
        {
            out.push(Err(Other::Script(script.into())));
        } else {
            return Err(format!("{at}: `{code}` is no command this test knows"));
        }
    }
    Ok(out)
}

/// Inline `` `polymorph ...` `` spans outside code blocks (a span may run over a line
/// break).
fn inline_commands(file: &str, text: &str) -> Vec<Cmd> {
    // The text outside code blocks, with the blocks' lines left empty to keep the numbering.
    let mut prose = String::new();
    let mut in_block = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
        } else if !in_block {
            prose.push_str(line);
        }
        prose.push('\n');
    }
    let mut out = Vec::new();
    let mut offset = 0;
    for (i, piece) in prose.split('`').enumerate() {
        // Spans are the odd pieces between backticks.
        if i % 2 == 1
            && let Some(rest) = piece.strip_prefix("polymorph ")
        {
            out.push(Cmd {
                at: format!("{file}:{}", 1 + prose[..offset].matches('\n').count()),
                words: words(rest),
                comment: String::new(),
                prose: true,
            });
        }
        offset += piece.len() + 1;
    }
    out
}

/// Checks a command's subcommand, options and their values against `--help`. Returns the
/// positional arguments.
fn check_options(cmd: &Cmd, helps: &BTreeMap<String, Help>) -> Result<Vec<String>, String> {
    let w = &cmd.words;
    let sub = w.first().ok_or("no subcommand")?;
    if sub == "--help" || sub == "--version" {
        return Ok(Vec::new());
    }
    let help = helps.get(sub).ok_or_else(|| {
        format!(
            "`polymorph {sub}`: no such subcommand (there are {:?})",
            helps.keys().collect::<Vec<_>>()
        )
    })?;
    let mut positionals = Vec::new();
    let mut depth = 0;
    let mut i = 1;
    while i < w.len() {
        let t = w[i].as_str();
        i += 1;
        match t {
            "[" => depth += 1,
            "]" => depth -= 1,
            "|" => {}
            _ if t.starts_with('-') && t != "-" => {
                let (name, inline) = match t.split_once('=') {
                    Some((n, v)) => (n, Some(v)),
                    None => (t, None),
                };
                let opt = help
                    .options
                    .iter()
                    .find(|o| {
                        name.strip_prefix("--") == Some(o.long.as_str())
                            || o.short.as_deref() == Some(name)
                    })
                    .ok_or_else(|| {
                        format!(
                            "`polymorph {sub}` has no option `{name}` (it has {})",
                            help.options
                                .iter()
                                .map(|o| format!("--{}", o.long))
                                .collect::<Vec<_>>()
                                .join(" ")
                        )
                    })?;
                if opt.takes_value {
                    let value = match inline {
                        Some(v) => Some(v),
                        None => {
                            let v = w.get(i).map(String::as_str).filter(|v| {
                                !["[", "]", "|"].contains(v) && (!v.starts_with('-') || *v == "-")
                            });
                            let left_out = cmd.prose && i == w.len();
                            if v.is_none() && !left_out {
                                return Err(format!(
                                    "`polymorph {sub}`: `{name}` takes a value, none is given"
                                ));
                            }
                            i += 1;
                            v
                        }
                    };
                    if let Some(value) = value
                        && !opt.choices.is_empty()
                        && !opt.choices.iter().any(|c| c == value)
                    {
                        return Err(format!(
                            "`polymorph {sub}`: `{name} {value}`: the values are {:?}",
                            opt.choices
                        ));
                    }
                } else {
                    // A flag: nothing after it in its bracket, nor after `=`.
                    let next = w.get(i).map(String::as_str);
                    if inline.is_some() || (depth > 0 && !matches!(next, Some("]" | "|"))) {
                        return Err(format!(
                            "`polymorph {sub}`: `{name}` is a flag but is shown with a value"
                        ));
                    }
                }
            }
            _ => positionals.push(t.to_string()),
        }
    }
    if depth != 0 {
        return Err("unbalanced brackets".into());
    }
    if positionals.len() > help.positionals {
        return Err(format!(
            "`polymorph {sub}` takes at most {} positional argument(s), given {positionals:?}",
            help.positionals
        ));
    }
    Ok(positionals)
}

/// The `--set NAME=VALUE` of a command, where VALUE is a number.
fn sets(cmd: &Cmd) -> Vec<(String, f64)> {
    cmd.words
        .windows(2)
        .filter(|p| p[0] == "--set")
        .filter_map(|p| {
            let (n, v) = p[1].split_once('=')?;
            Some((n.to_string(), v.parse().ok()?))
        })
        .collect()
}

/// Beyond the options: a model file of the repository that a command names must check (with
/// its `--set` values), and a sweep of one must plan (`--emit slurm`, into a scratch folder).
/// Returns the number of runs of a planned sweep.
fn check_command(cmd: &Cmd, helps: &BTreeMap<String, Help>) -> Result<Option<usize>, String> {
    let positionals = check_options(cmd, helps)?;
    let sub = cmd.words[0].as_str();
    // A model of the repository (`models/...`) must be there; other paths (`model.pm`,
    // `/home/me/colony.pm`) are the reader's.
    if let Some(p) = positionals.first()
        && p.starts_with("models/")
        && !root().join(p).is_file()
    {
        return Err(format!("there is no {p}"));
    }
    let Some(model) = positionals
        .first()
        .filter(|p| p.ends_with(".pm") && root().join(p).is_file())
    else {
        return Ok(None);
    };
    if matches!(sub, "check" | "run" | "snapshot" | "sweep") {
        let opts = Options {
            overrides: sets(cmd),
        };
        let (source, checked) = check_file(&root().join(model), &opts).map_err(|d| d.message)?;
        if checked.has_errors() {
            return Err(Renderer::plain().render_all(&checked.diagnostics, model, &source));
        }
    }
    if sub != "sweep" {
        return Ok(None);
    }
    let dir = fresh_dir("plan");
    let mut args: Vec<&str> = Vec::new();
    let mut skip = false;
    for w in &cmd.words {
        if std::mem::take(&mut skip) {
            continue;
        }
        if w == "-o" || w == "--out" {
            skip = true;
            continue;
        }
        args.push(w);
    }
    let dir_s = dir.join("sweep").display().to_string();
    args.extend(["-o", &dir_s]);
    if !cmd.words.iter().any(|w| w == "--emit") {
        args.extend(["--emit", "slurm"]);
    }
    let o = polymorph(&args, root());
    if !o.status.success() {
        return Err(format!("{args:?} does not plan: {}", text(&o.stderr)));
    }
    let runs = std::fs::read_to_string(dir.join("sweep/sweep.csv"))
        .map_err(|e| format!("sweep.csv: {e}"))?
        .lines()
        .count()
        - 1;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Some(runs))
}

/// An example's options must appear in its source as string literals (the examples parse
/// their arguments by hand), and so must the names given to `--only`.
fn check_example(name: &str, args: &[String]) -> Result<(), String> {
    let src = read(&format!("examples/{name}.rs"));
    let mut prev = "";
    for a in args {
        if a.starts_with('-') && !src.contains(&format!("\"{a}\"")) {
            return Err(format!("example `{name}` has no option `{a}`"));
        }
        if prev == "--only" && !a.split(',').all(|p| src.contains(&format!("\"{p}\""))) {
            return Err(format!("example `{name}` has no problem `{a}`"));
        }
        prev = a;
    }
    Ok(())
}

fn check_script(path: &str) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    let meta = std::fs::metadata(root().join(path)).map_err(|e| format!("{path}: {e}"))?;
    if meta.permissions().mode() & 0o111 == 0 {
        return Err(format!("{path} is not executable"));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Output

fn is_listing_header(line: &str) -> bool {
    line.strip_prefix("model ")
        .is_some_and(|r| r.starts_with("     ") && r.trim_end().ends_with(')') && r.contains(" ("))
}

/// Compares an abridged listing with the real output. A line that is only `...` stands for
/// any number of lines (none included); a line ending in `...` must be the start of its real
/// line; every other line must be its real line exactly. Lines not separated by a `...` line
/// are consecutive in the real output, and without a final `...` the real output ends there.
fn matches_abridged(shown: &str, real: &str) -> Result<(), String> {
    let real: Vec<&str> = real.lines().map(str::trim_end).collect();
    let shown: Vec<&str> = shown.lines().map(str::trim_end).collect();
    fn fits(s: &str, r: &str) -> bool {
        match s.strip_suffix("...") {
            Some(prefix) => r.starts_with(prefix),
            None => s == r,
        }
    }
    // Backtracking over where each `...` resumes; listings are short.
    fn go(shown: &[&str], real: &[&str]) -> bool {
        match shown.split_first() {
            None => real.is_empty(),
            Some((s, rest)) if s.trim() == "..." => (0..=real.len()).any(|k| go(rest, &real[k..])),
            Some((s, rest)) => real.first().is_some_and(|r| fits(s, r)) && go(rest, &real[1..]),
        }
    }
    if go(&shown, &real) {
        return Ok(());
    }
    // Say where: the first shown line that appears nowhere.
    let missing = shown
        .iter()
        .find(|s| s.trim() != "..." && !real.iter().any(|r| fits(s, r)));
    Err(match missing {
        Some(s) => format!(
            "the line `{s}` is not in the real output:\n{}",
            real.join("\n")
        ),
        None => format!(
            "the lines are there but not in this order or not consecutive:\n{}",
            real.join("\n")
        ),
    })
}

/// Lines of a file that a diagnostic block does not show but its input needs, by the file
/// name in its `╭─[FILE:LINE:COL]`: language.md §6's `bad.pm` is "a small file" whose lines
/// 3 and 4 are shown; its first two lines are these.
const UNSHOWN_LINES: &[(&str, &[&str])] =
    &[("bad.pm", &["model bad", "time { dt = 1e-4; end = 1 }"])];

/// Rebuilds the input of a diagnostic block from the source lines it shows (`N │ text`) and
/// [`UNSHOWN_LINES`], runs `polymorph check` on it, and compares: the block must be the end
/// of what `check` prints on standard error, exactly; standard output is empty.
fn check_diagnostic(b: &Block) -> Result<(), String> {
    let body = &b.body;
    let file = body
        .lines()
        .find_map(|l| l.split_once("╭─[").map(|(_, r)| r))
        .and_then(|r| r.split(':').next())
        .ok_or("no `╭─[FILE:LINE:COL]`")?;
    let mut lines: BTreeMap<usize, String> = BTreeMap::new();
    for l in body.lines() {
        if let Some((n, src)) = l.split_once(" │ ")
            && let Ok(n) = n.trim().parse::<usize>()
        {
            lines.insert(n, src.to_string());
        }
    }
    let unshown = UNSHOWN_LINES
        .iter()
        .find(|(f, _)| *f == file)
        .map_or(&[][..], |(_, l)| *l);
    for (i, l) in unshown.iter().enumerate() {
        if lines.insert(i + 1, l.to_string()).is_some() {
            return Err(format!("line {} of {file} is shown and unshown", i + 1));
        }
    }
    let last = *lines.keys().last().ok_or("no source line shown")?;
    let source: Vec<String> = (1..=last)
        .map(|n| {
            lines
                .get(&n)
                .cloned()
                .ok_or_else(|| format!("line {n} of {file} is neither shown nor in UNSHOWN_LINES"))
        })
        .collect::<Result<_, _>>()?;
    let dir = fresh_dir("diagnostic");
    std::fs::write(dir.join(file), source.join("\n") + "\n").unwrap();
    let o = polymorph(&["check", file], &dir);
    let err = text(&o.stderr);
    let trim = |s: &str| s.lines().map(str::trim_end).collect::<Vec<_>>().join("\n");
    if o.status.code() != Some(1) || !o.stdout.is_empty() {
        return Err(format!(
            "`polymorph check {file}` exit {:?}, stdout:\n{}",
            o.status.code(),
            text(&o.stdout)
        ));
    }
    let _ = std::fs::remove_dir_all(&dir);
    if !trim(&err).ends_with(&trim(body)) {
        return Err(format!(
            "`polymorph check {file}` prints\n{err}\nwhich does not end with the block"
        ));
    }
    Ok(())
}

/// Replaces every run of digits (with a decimal point inside) by `#`: the shape of a line
/// whose numbers come from another run.
fn shape(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            while chars
                .peek()
                .is_some_and(|d| d.is_ascii_digit() || *d == '.')
            {
                chars.next();
            }
            out.push('#');
        } else {
            out.push(c);
        }
    }
    out
}

/// Replaces the text between `from` and the next `to` (a pid, a host, a path) by `_`.
fn blank(s: &str, from: &str, to: &str) -> String {
    match s.split_once(from) {
        Some((a, b)) => match b.split_once(to) {
            Some((_, c)) => format!("{a}{from}_{to}{c}"),
            None => format!("{a}{from}_"),
        },
        None => s.into(),
    }
}

// ---------------------------------------------------------------------------------------
// The tests

#[test]
fn every_code_block_in_the_docs_is_understood() {
    let mut kinds: BTreeMap<Kind, usize> = BTreeMap::new();
    for b in all_blocks() {
        let kind = classify(&b).unwrap_or_else(|| {
            panic!(
                "{}: a code block this test does not understand; teach tests/docs.rs its kind:\n{}",
                b.at(),
                b.body
            )
        });
        *kinds.entry(kind).or_default() += 1;
        if kind == Kind::Commands {
            command_lines(&b).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    // Every kind this file knows occurs: a kind that no longer occurs is dead code here.
    for kind in [
        Kind::Model,
        Kind::Fragment,
        Kind::Commands,
        Kind::CheckListing,
        Kind::Diagnostic,
        Kind::SweepLog,
        Kind::CollectReport,
        Kind::CollectWarning,
        Kind::Diagram,
    ] {
        assert!(kinds.contains_key(&kind), "no {kind:?} block: {kinds:?}");
    }
    // Every other program's line that is skipped still occurs.
    let all: String = doc_files().iter().map(|f| read(f)).collect();
    for (prefix, why) in OTHER_PROGRAMS {
        assert!(
            all.lines().any(|l| l.trim_start().starts_with(prefix)),
            "OTHER_PROGRAMS skips `{prefix}` ({why}), which no doc has any more"
        );
    }
}

#[test]
fn every_model_in_the_docs_checks() {
    for b in blocks_of(Kind::Model) {
        let file = root().join("models/model_from_the_docs.pm");
        check_model(&b.body, &file)
            .unwrap_or_else(|e| panic!("{}:\n{}\ngives\n{e}", b.at(), b.body));
    }
}

/// language.md §1 shows the default scene "comments shortened": apart from comments it is
/// models/morphogen_growth.pm, so both give the same typed IR.
#[test]
fn the_first_example_of_the_language_is_the_bundled_default_scene() {
    let b = blocks_of(Kind::Model)
        .into_iter()
        .find(|b| b.file == "docs/language.md" && b.first_line() == "model morphogen_growth")
        .expect("language.md §1 shows `model morphogen_growth`");
    let path = root().join("models/morphogen_growth.pm");
    let shown = check_model(&b.body, &path).unwrap();
    let bundled = check_model(&read("models/morphogen_growth.pm"), &path).unwrap();
    let (shown, bundled) = (
        polymorph::ir::dump::dump(&shown),
        polymorph::ir::dump::dump(&bundled),
    );
    assert!(
        shown == bundled,
        "language.md §1 differs from models/morphogen_growth.pm:\n{}",
        similar::TextDiff::from_lines(&bundled, &shown).unified_diff()
    );
}

#[test]
fn every_model_fragment_in_the_docs_checks() {
    let mut used = BTreeSet::new();
    let mut failures = Vec::new();
    for b in blocks_of(Kind::Fragment) {
        match check_fragment(&b) {
            Ok(kws) => used.extend(kws),
            Err(e) => failures.push(format!("{}: {e}", b.at())),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    let unused: Vec<_> = WRAPPED.iter().filter(|k| !used.contains(**k)).collect();
    assert!(unused.is_empty(), "wrappers no fragment uses: {unused:?}");
    for k in WRAPPED {
        assert!(
            wrapper(k).is_some(),
            "WRAPPED lists `{k}` but wrapper() has none"
        );
    }
}

#[test]
fn every_polymorph_command_in_the_docs_uses_subcommands_and_options_that_exist() {
    let helps = helps();
    let mut failures = Vec::new();
    let mut checked = 0;
    for b in blocks_of(Kind::Commands) {
        let mut planned = None;
        for line in command_lines(&b).unwrap() {
            let result = match &line {
                Ok(cmd) => check_command(cmd, &helps).map(|runs| {
                    planned = runs.or(planned);
                    // `polymorph collect DIR   # DIR/collect.csv: N rows`: the sweep planned
                    // above it in the block has N runs.
                    let rows = cmd.comment.split_whitespace().collect::<Vec<_>>();
                    if cmd.words[0] == "collect"
                        && let Some(p) = rows.iter().position(|w| *w == "rows")
                        && p > 0
                        && let Ok(n) = rows[p - 1].parse::<usize>()
                    {
                        assert_eq!(planned, Some(n), "{}: `{}`", cmd.at, cmd.comment);
                    }
                }),
                Err(Other::Example(name, args)) => check_example(name, args),
                Err(Other::Script(path)) => check_script(path),
            };
            checked += 1;
            if let Err(e) = result {
                let at = match &line {
                    Ok(c) => c.at.clone(),
                    Err(_) => b.at(),
                };
                failures.push(format!("{at}: {e}"));
            }
        }
    }
    for f in doc_files() {
        for cmd in inline_commands(&f, &read(&f)) {
            checked += 1;
            if let Err(e) = check_command(&cmd, &helps) {
                failures.push(format!(
                    "{}: `polymorph {}`: {e}",
                    cmd.at,
                    cmd.words.join(" ")
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(checked >= 30, "only {checked} command lines found");
}

#[test]
fn the_check_listing_in_the_docs_is_what_check_prints() {
    for b in blocks_of(Kind::CheckListing) {
        let header = b.first_line();
        let path = header[..header.len() - 1].rsplit_once(" (").unwrap().1;
        let o = polymorph(&["check", path], root());
        assert!(o.status.success(), "{}: polymorph check {path}", b.at());
        matches_abridged(&b.body, &text(&o.stdout)).unwrap_or_else(|e| panic!("{}: {e}", b.at()));
    }
}

#[test]
fn the_diagnostic_in_the_docs_is_what_check_prints() {
    for b in blocks_of(Kind::Diagnostic) {
        check_diagnostic(&b).unwrap_or_else(|e| panic!("{}: {e}\n{}", b.at(), b.body));
    }
}

/// The model of the sweep that shows sweeps.md's log and reports: params `k` and `g` (the
/// log's `k=1 g=1`), a species `m` (the warning's `m_total`) and a species `c` that blows up
/// (the report's failed run) where k g > 1.5, which in the sweep below is runs 6 and 7.
const SWEEP_MODEL: &str = "\
model colony
param k = 1
param g = 1
time   { dt = 1e-3; end = 0.05; frames = 5 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 0.1 }
species m { diffusivity = 0.01; reaction = -k * m + g }
species c { diffusivity = 0.01; initial = 1; reaction = (k * g > 1.5) * 100 * c^2 }
";

/// sweeps.md shows run 5's log for `k=1 g=1 replicate 1`, collect's report with a run that
/// failed with exit 3, and the warning for a `summary.csv` whose line 2 has `x` for m_total.
/// `--vary k=0.5,1 --vary g=1,2 --replicates 2` in `out/k` makes exactly these: run 5 is
/// (k=1, g=1, replicate 1), runs 6 and 7 (k=1, g=2) blow up, and run 3's summary is damaged
/// by hand. Rules: the log's lines are the real ones but for the pid and host of the first
/// and the model's path in the second (the seed, from the default sweep seed 1, is exact);
/// the warning is exact; the counts line has the real one's shape (every number may differ:
/// the block's sweep is another), and the failed run's line is run 7's but for the host (c'
/// = 100 c^2 from c = 1 with dt = 1e-3 overflows at step 22, as shown).
#[test]
fn the_sweep_log_and_collect_report_in_the_docs_are_what_a_sweep_prints() {
    let dir = fresh_dir("sweep");
    std::fs::write(dir.join("colony.pm"), SWEEP_MODEL).unwrap();
    let o = polymorph(
        &[
            "sweep",
            "colony.pm",
            "--vary",
            "k=0.5,1",
            "--vary",
            "g=1,2",
            "--replicates",
            "2",
            "-o",
            "out/k",
            "--jobs",
            "2",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));

    for b in blocks_of(Kind::SweepLog) {
        let first = b.first_line();
        let id = &first[..first.find(' ').unwrap()];
        let log = std::fs::read_to_string(dir.join(format!("out/k/logs/{id}.log"))).unwrap();
        let norm = |s: &str| {
            let s = blank(s, ", pid ", " on ");
            let s = blank(&s, " on ", ")");
            blank(&s, "polymorph run ", " ")
        };
        let real: Vec<String> = log.lines().map(norm).collect();
        for (i, shown) in b.body.lines().enumerate() {
            assert_eq!(
                real.get(i).map(String::as_str),
                Some(norm(shown).as_str()),
                "{}: line {} of the block is not the log's:\n{log}",
                b.at(),
                i + 1
            );
        }
    }

    // Damage run 3's summary: line 2, m_total.
    let summary = dir.join("out/k/run_0003/summary.csv");
    let csv = std::fs::read_to_string(&summary).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let col = lines[0].split(',').position(|c| c == "m_total").unwrap();
    let mut row: Vec<&str> = lines[1].split(',').collect();
    row[col] = "x";
    lines[1] = row.join(",");
    std::fs::write(&summary, lines.join("\n") + "\n").unwrap();

    let o = polymorph(&["collect", "out/k"], &dir);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let report = text(&o.stderr);
    for b in blocks_of(Kind::CollectWarning) {
        assert!(
            report.starts_with(&b.body),
            "{}: collect's report does not start with the block:\n{report}",
            b.at()
        );
    }
    for b in blocks_of(Kind::CollectReport) {
        let mut shown = b.body.lines();
        let counts = shown.next().unwrap();
        assert!(
            report.lines().any(|l| shape(l) == shape(counts)),
            "{}: no line like `{counts}` in collect's report:\n{report}",
            b.at()
        );
        for line in shown {
            let id = line.split_whitespace().next().unwrap();
            let real = report
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{id} failed")))
                .unwrap_or_else(|| panic!("{}: {id} did not fail:\n{report}", b.at()));
            let host = |s: &str| blank(s, " on ", ")");
            assert_eq!(host(real), host(line), "{}: the failed run's line", b.at());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// language.md §8 lists places where the checker accepts or rejects more than the page
/// suggests. Each is tried here: when one is fixed, this fails and the gap leaves the page.
#[test]
fn the_known_gaps_in_the_language_docs_are_still_gaps() {
    let doc = read("docs/language.md");
    let section = doc
        .split_once("## 8. Known gaps")
        .expect("language.md has §8 Known gaps")
        .1;
    let gaps: Vec<&str> = section
        .lines()
        .filter_map(|l| l.strip_prefix("- "))
        .collect();
    // Each gap, by the start of its bullet: a model that shows it, and whether that model is
    // (wrongly) accepted.
    let known: &[(&str, &str, bool)] = &[];
    assert_eq!(
        gaps.len(),
        known.len(),
        "§8 lists {gaps:?}; give each a model here"
    );
    for gap in &gaps {
        let (_, model, accepted) = known
            .iter()
            .find(|(start, _, _)| gap.starts_with(start))
            .unwrap_or_else(|| panic!("no model here for the gap `{gap}`"));
        let checked = check_source(model, Path::new("gap.pm"), &Options::default());
        assert_eq!(
            !checked.has_errors(),
            *accepted,
            "the gap `{gap}` is closed: remove it from language.md §8"
        );
    }
}

/// The gap language.md §8 listed until issue 22: a diffusivity given by a cell expression
/// that is negative in the starting cells passes the checker alone, but `check` and `run`
/// evaluate it over those cells and refuse it, at its place.
#[test]
fn a_diffusivity_negative_in_a_starting_cell_is_refused() {
    let model = "time { dt = 1e-4; end = 1 }\n\
                 domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\n\
                 tissue { circle(radius: 1, vertices: 40) }\n\
                 cells { d = -1 }\n\
                 species s { diffusivity { inside = cell.d; outside = 1 } }\n";
    let checked = check_source(model, Path::new("gap.pm"), &Options::default());
    let ir = checked.ir.expect("the expression alone is valid");
    let assessed = polymorph::sim::start::assess(&ir, model, "gap.pm", 1);
    assert!(!assessed.ok());
    let d = &assessed.errors[0];
    assert_eq!(d.code, "pm::out-of-range");
    assert!(
        d.message.contains("is -1 in starting cell 0"),
        "{}",
        d.message
    );
    let at = d.primary.as_ref().expect("located").span;
    assert!(model[at.start..at.end].contains("cell.d"), "{at:?}");
}

/// Each check above on a wrong input: none of them passes whatever it is given.
#[test]
fn the_doc_checks_reject_what_is_wrong() {
    let block = |body: &str| Block {
        file: "test".into(),
        line: 1,
        info: String::new(),
        body: body.into(),
    };
    // Fragments with an undeclared name, a misspelt setting, a wrong second alternative.
    for bad in [
        "species c2 { diffusivity = 32; reaction = -k9 * c2 }\n",
        "mechanics { area_stifness = 1 }\n",
        "time { dt = 1e-4; end = 10 }\ntime { dt = 1e-4; steps = 0 }\n",
    ] {
        let b = block(bad);
        assert_eq!(classify(&b), Some(Kind::Fragment));
        assert!(check_fragment(&b).is_err(), "{bad}");
    }
    // A whole model that is unstable.
    let unstable = "time { dt = 1; end = 10 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 0.1 }\n\
                    species c { diffusivity = 1 }\n";
    assert_eq!(classify(&block(unstable)), Some(Kind::Model));
    assert!(check_model(unstable, Path::new("u.pm")).is_err());
    // Prose is no model, nor a command.
    assert_eq!(classify(&block("Some text that is not code\n")), None);

    // Options that do not exist, a flag with a value, a missing value, a wrong choice, one
    // positional too many, an unknown subcommand.
    let helps = helps();
    let cmd = |s: &str| Cmd {
        at: "test".into(),
        words: words(s),
        comment: String::new(),
        prose: false,
    };
    for bad in [
        "run MODEL --frobnicate",
        "check MODEL [--ir NAME]",
        "run MODEL --seed",
        "sweep MODEL --emit pbs",
        "check MODEL OTHER",
        "simulate MODEL",
        "collect DIR -x",
    ] {
        assert!(check_options(&cmd(bad), &helps).is_err(), "{bad}");
    }
    assert!(
        check_options(
            &cmd("snapshot MODEL [--check FILE | --update FILE]"),
            &helps
        )
        .is_ok()
    );
    // A model named by a command must check with its --set values.
    assert!(check_command(&cmd("check models/morphogen_growth.pm --set TT=2"), &helps).is_err());
    assert!(check_example("accuracy", &["--fast".into()]).is_err());
    assert!(check_example("accuracy", &["--only".into(), "nothing_such".into()]).is_err());

    // An abridged listing: a changed line, a line out of order, an omission without `...`.
    let real = "a\nb\nc\nd\n";
    assert!(matches_abridged("a\n...\nd\n", real).is_ok());
    assert!(matches_abridged("a\nb...\n...\n", real).is_ok());
    assert!(matches_abridged("a\nx\n...\n", real).is_err());
    assert!(matches_abridged("a\n...\nc\nb\n...\n", real).is_err());
    assert!(matches_abridged("a\nc\n...\n", real).is_err());
    assert!(matches_abridged("a\nb\n", real).is_err());

    // A diagnostic block that is not what check prints (another help line).
    let diag = blocks_of(Kind::Diagnostic).remove(0);
    let wrong = block(&diag.body.replace("did you mean", "perhaps"));
    assert!(check_diagnostic(&wrong).is_err());

    // The report's shape rule tells numbers from words.
    assert_eq!(shape("12 runs: 1.5 x"), "# runs: # x");
    assert_ne!(shape("12 runs: 10 done"), shape("12 runs: 10 finished"));
}
