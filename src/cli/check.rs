//! `polymorph check MODEL`: the diagnostics, then what the model sets up (grid, tissue,
//! stability numbers, memory), the plan and the kernels.

use super::args::parse_set;
use super::console::{emit, emitln, print_diagnostics};
use crate::exit;
use crate::ir::model::ModelIr;
use crate::jit::codegen::{self, Compiled};
use crate::jit::kernel::{Kernel, KernelSpec, kernel_specs};
use crate::lang::check::{self, Checked, Options};
use crate::lang::diagnostics::Diagnostic;
use std::path::PathBuf;

#[derive(Debug, Clone, clap::Args)]
pub struct CheckArgs {
    /// The model file (.pm).
    pub model: PathBuf,
    /// Override a param: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, f64)>,
    /// Print the checked model's typed IR.
    #[arg(long)]
    pub ir: bool,
    /// Use the reference interpreter instead of compiling the kernels.
    #[arg(long)]
    pub no_jit: bool,
    /// Print how long parsing, checking and compiling each kernel took.
    #[arg(long)]
    pub timings: bool,
    /// Seed of the starting cells' draws, which the numbers are evaluated over (as `run`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `polymorph check`; returns the exit code (invalid also for an unstable model).
pub fn check(args: &CheckArgs) -> i32 {
    let display = args.model.display().to_string();
    let opts = Options {
        overrides: args.set.clone(),
    };
    let (source, checked) = match check::check_file(&args.model, &opts) {
        Ok(x) => x,
        Err(d) => {
            print_diagnostics(&[d], &display, "");
            return exit::INVALID;
        }
    };
    print_diagnostics(&checked.diagnostics, &display, &source);
    let Some(ir) = &checked.ir else {
        let n = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!(
            "error: {display} has {n} error{}",
            if n == 1 { "" } else { "s" }
        );
        return exit::INVALID;
    };
    let jit = !args.no_jit;
    if args.ir {
        emit(&crate::ir::dump::dump(ir));
    }
    let specs = kernel_specs(ir);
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
    let assessed = crate::sim::start::assess(ir, &source, &display, args.seed);
    print_diagnostics(&assessed.errors, &display, &source);
    for w in &assessed.warnings {
        eprintln!("warning: {w}");
    }
    if !args.ir {
        emit(&assessed.summary);
        emit(&crate::sim::plan::Plan::new(ir).text());
        print_kernels(ir, &specs, jit);
    }
    if args.timings {
        print_timings(&checked, compiled.as_ref());
    }
    if !assessed.errors.is_empty() {
        let n = assessed.errors.len();
        eprintln!(
            "error: {display} has {n} error{} in its starting cells",
            if n == 1 { "" } else { "s" }
        );
        return exit::INVALID;
    }
    if !assessed.stable {
        eprintln!("error: {display}: this model is numerically unstable as set up");
        for line in assessed.unstable_lines() {
            eprintln!("  {line}");
        }
        eprintln!("  help: the stability lines above say what to change");
        return exit::INVALID;
    }
    exit::OK
}

/// The `kernels` line: each kernel's role and size, or that it was folded away.
fn print_kernels(ir: &ModelIr, specs: &[KernelSpec], jit: bool) {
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
    emitln!(
        "kernels    {how}: {}",
        if kernels.is_empty() {
            "none".into()
        } else {
            kernels.join(", ")
        }
    );
}

fn ms(d: std::time::Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

/// `--timings`: parse and check, and with the JIT each kernel's compile time.
fn print_timings(checked: &Checked, compiled: Option<&Compiled>) {
    emitln!(
        "timings    parse {}, check {}",
        ms(checked.parse_time),
        ms(checked.check_time)
    );
    if let Some(c) = compiled {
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
