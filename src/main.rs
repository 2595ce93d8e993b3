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
    // headless (no X or Wayland display): Mesa's device-selection layer,
    // which orders GPUs by the display's, would probe for a Wayland display
    // because wgpu enables the surface extensions, and libwayland prints
    // "error: XDG_RUNTIME_DIR is invalid or not set" three times; without
    // a display it has nothing to select by, so it is left out (the
    // loader's own switch; a value the user set stays)
    let unset = |k: &str| std::env::var_os(k).is_none_or(|v| v.is_empty());
    if unset("DISPLAY") && unset("WAYLAND_DISPLAY") && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // SAFETY: no other thread exists yet (nothing reads the
        // environment concurrently)
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    // --help and --version: printed here so that a failed write (a full
    // disk, /dev/full) is an error, not exit 0
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) if e.use_stderr() => e.exit(),
        Err(e) => {
            use std::io::Write;
            let text = e.render().to_string();
            let mut out = std::io::stdout().lock();
            return match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(err) if err.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(err) => {
                    eprintln!("inbetween: standard output: {err}");
                    ExitCode::from(1)
                }
            };
        }
    };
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
