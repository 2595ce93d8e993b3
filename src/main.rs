//! The `inbetween` command: evaluate, measure, sample and plot keyframe
//! files, run the crowd demo, and describe the GPU.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // past a file size limit (`ulimit -f`) a write fails with EFBIG instead
    // of the signal ending the process, so the temporary file of `-o` is
    // removed and the error reported
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to "ignore" before any other
    // thread exists; no handler runs.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let args = cli::Cli::parse();
    // SIGINT, SIGTERM, SIGHUP: the temporary file of `-o` is removed
    cli::on_signals();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        // a reader that stopped reading (`| head`) is not an error
        Err(_) if cli::stdout_closed() => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("inbetween: {e}");
            if e.is_input_error() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
