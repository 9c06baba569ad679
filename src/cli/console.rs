//! What the commands print: standard output that survives a closed pipe, and diagnostics and
//! errors on standard error, which never stop a command either: a run whose standard error
//! is a pipe that was closed (`polymorph run m.pm 2>&1 | head -1`) goes on to its end, since
//! what it makes is its folder, not its messages.

use crate::lang::diagnostics::{Diagnostic, Renderer};
use std::io::IsTerminal;

/// Writes a line to standard output through [`emit`].
macro_rules! emitln {
    ($($arg:tt)*) => { $crate::cli::console::emit(&format!("{}\n", format!($($arg)*))) };
}
pub(crate) use emitln;

/// Writes a line to standard error through [`say`].
macro_rules! sayln {
    ($($arg:tt)*) => { $crate::cli::console::say(&format!("{}\n", format!($($arg)*))) };
}
pub(crate) use sayln;

/// Writes to standard error; a closed or full stream is ignored (`eprint!` would panic).
pub fn say(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|_| err.flush());
}

/// Writes to standard output; a closed pipe (`polymorph check m.pm | head`) ends the program
/// quietly instead of panicking.
pub fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if out
        .write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .is_err()
    {
        std::process::exit(crate::exit::OK);
    }
}

/// Colours on a terminal, unless NO_COLOR is set.
pub fn renderer() -> Renderer {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        Renderer::coloured()
    } else {
        Renderer::plain()
    }
}

pub fn print_diagnostics(diags: &[Diagnostic], file: &str, source: &str) {
    let r = renderer();
    for d in diags {
        say(&format!("{}\n", r.render(d, file, source)));
    }
}

/// Prints a sweep error the way every command prints one and returns its exit code.
pub fn sweep_error(e: crate::sweep::Error) -> i32 {
    sayln!("error: {e}");
    e.code
}
