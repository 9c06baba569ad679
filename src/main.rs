//! The `polymorph` command line.

use clap::{Parser, Subcommand};
use polymorph::exit;
use polymorph::jit::codegen;
use polymorph::jit::kernel::{Kernel, KernelSpec, kernel_specs};
use polymorph::lang::check::{self, Options};
use polymorph::lang::diagnostics::{Diagnostic, Renderer};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

macro_rules! emitln {
    ($($arg:tt)*) => { emit(&format!("{}\n", format!($($arg)*))) };
}

#[derive(Parser)]
#[command(
    name = "polymorph",
    version,
    about = "2D tissue morphogenesis from declarative .pm model files"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check a model and print what it sets up: grid, tissue, stability numbers, memory.
    Check {
        /// The model file (.pm).
        model: PathBuf,
        /// Override a param: --set NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
        set: Vec<(String, f64)>,
        /// Print the checked model's typed IR.
        #[arg(long)]
        ir: bool,
        /// Use the reference interpreter instead of compiling the kernels.
        #[arg(long)]
        no_jit: bool,
        /// Print how long parsing, checking and compiling each kernel took.
        #[arg(long)]
        timings: bool,
    },
}

fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. --set T=20)"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("`{s}` has no name before `=`"));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in --set {s})", value.trim()))?;
    Ok((name.to_string(), v))
}

fn renderer() -> Renderer {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        Renderer::coloured()
    } else {
        Renderer::plain()
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                exit::USAGE
            } else {
                exit::OK
            };
            let _ = e.print();
            return ExitCode::from(code as u8);
        }
    };
    let code = match cli.command {
        Command::Check {
            model,
            set,
            ir,
            no_jit,
            timings,
        } => cmd_check(model, set, ir, !no_jit, timings),
    };
    ExitCode::from(code as u8)
}

fn print_diagnostics(diags: &[Diagnostic], file: &str, source: &str) {
    let r = renderer();
    for d in diags {
        eprint!("{}", r.render(d, file, source));
        eprintln!();
    }
}

/// Writes to standard output; a closed pipe (`polymorph check m.pm | head`) ends the program
/// quietly instead of panicking.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if out
        .write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .is_err()
    {
        std::process::exit(exit::OK);
    }
}

fn ms(d: std::time::Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

fn cmd_check(
    model: PathBuf,
    set: Vec<(String, f64)>,
    dump_ir: bool,
    jit: bool,
    timings: bool,
) -> i32 {
    let display = model.display().to_string();
    let opts = Options { overrides: set };
    let (source, checked) = match check::check_file(&model, &opts) {
        Ok(x) => x,
        Err(d) => {
            print_diagnostics(&[d], &display, "");
            return exit::INVALID;
        }
    };
    print_diagnostics(&checked.diagnostics, &display, &source);
    let Some(ir) = checked.ir else {
        let n = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!(
            "error: {display} has {n} error{}",
            if n == 1 { "" } else { "s" }
        );
        return exit::INVALID;
    };
    if dump_ir {
        emit(&polymorph::ir::dump::dump(&ir));
    }
    let specs = kernel_specs(&ir);
    let compiled = if jit {
        match codegen::compile(&ir.arena, &specs) {
            Ok(c) => Some(c),
            Err(e) => {
                report_ice(&e, &specs, &display, &source);
                return exit::INVALID;
            }
        }
    } else {
        None
    };
    let (text, stable) = polymorph::report::summary(&ir, &source, &display);
    if !dump_ir {
        emit(&text);
    }
    let kernels: Vec<String> = specs
        .iter()
        .map(|spec| {
            let k = Kernel::new(&ir.arena, spec);
            let n = k.computed.len();
            if n == 0 {
                format!("{} (constant: folded, never called)", spec.role.name())
            } else {
                format!(
                    "{} ({n} of {} outputs from {} inputs)",
                    spec.role.name(),
                    k.outputs.len(),
                    k.inputs.len()
                )
            }
        })
        .collect();
    let how = if jit {
        "compiled with Cranelift"
    } else {
        "interpreted (--no-jit)"
    };
    if !dump_ir {
        emitln!(
            "kernels    {how}: {}",
            if kernels.is_empty() {
                "none".into()
            } else {
                kernels.join(", ")
            }
        );
    }
    if timings {
        emitln!(
            "timings    parse {}, check {}",
            ms(checked.parse_time),
            ms(checked.check_time)
        );
        if let Some(c) = &compiled {
            let mut total = c.finalize_time;
            let parts: Vec<String> = c
                .kernels
                .iter()
                .map(|k| {
                    total += k.compile_time;
                    format!("{} {}", k.kernel.role.name(), ms(k.compile_time))
                })
                .collect();
            emitln!(
                "           jit {}, link {}; all kernels {}",
                parts.join(", "),
                ms(c.finalize_time),
                ms(total)
            );
        }
    }
    if stable { exit::OK } else { exit::INVALID }
}

/// A code generator failure is our bug: say so, with the kernel and the model text it came from.
fn report_ice(e: &codegen::JitError, specs: &[KernelSpec], display: &str, source: &str) {
    let span = specs
        .iter()
        .find(|s| s.role.name() == e.kernel)
        .and_then(|s| s.span);
    let mut d = Diagnostic::error(
        "pm::internal",
        format!("internal compiler error in the {} kernel", e.kernel),
    )
    .help(format!(
        "this is a bug in PolyMorph, not in your model; please report it with the model file. \
             `--no-jit` runs the interpreter instead. Details: {}",
        e.message.lines().next().unwrap_or("")
    ));
    if let Some(sp) = span {
        d = d.at(sp, "while compiling this");
    }
    print_diagnostics(&[d], display, source);
    eprintln!(
        "internal compiler error: the {} kernel failed to compile",
        e.kernel
    );
}
