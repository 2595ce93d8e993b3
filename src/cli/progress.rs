//! Progress on standard error for work that takes seconds: crowd frames,
//! bench workloads, large bakes. Hidden when standard error is not a
//! terminal (a pipe, a log file, CI) and with `--quiet`; never on
//! standard output, so it never mixes with the data.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// `--quiet`: no progress at all.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given: no progress and no notices.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Prints `inbetween: <notice>` on standard error unless `--quiet`: what
/// was chosen for the user (the adapter, the CPU for a global
/// polynomial, what an export or a picture leaves out by design).
/// Warnings about the output itself are printed with `eprintln!`, always.
pub fn notice(args: std::fmt::Arguments) {
    if !quiet() {
        eprintln!("inbetween: {args}");
    }
}

/// Whether progress is drawn: standard error is a terminal and `--quiet`
/// was not given.
pub fn shown() -> bool {
    !QUIET.load(Ordering::Relaxed) && std::io::stderr().is_terminal()
}

/// A bar of `len` steps counted in `unit` ("frames", "rows", ...),
/// labelled `what`; a hidden one where [`shown`] is false.
pub fn bar(len: u64, what: &str, unit: &str) -> ProgressBar {
    if !shown() {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(&format!(
        "{{msg}} [{{bar:32}}] {{human_pos}}/{{human_len}} {unit} ({{eta}} left)"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr())
        .with_style(style)
        .with_message(what.to_owned())
}
