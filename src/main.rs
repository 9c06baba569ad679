//! The `polymorph` command line.

use clap::{Parser, Subcommand};
use polymorph::exit;
use polymorph::lang::check::{self, Options};
use polymorph::lang::diagnostics::{Diagnostic, Renderer};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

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
        Command::Check { model, set, ir } => cmd_check(model, set, ir),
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

fn cmd_check(model: PathBuf, set: Vec<(String, f64)>, dump_ir: bool) -> i32 {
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
        print!("{}", polymorph::ir::dump::dump(&ir));
        return exit::OK;
    }
    let (text, stable) = polymorph::report::summary(&ir, &source, &display);
    print!("{text}");
    if stable { exit::OK } else { exit::INVALID }
}
