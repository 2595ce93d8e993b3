//! Where the command's output goes: standard output, or the file of `-o`.
//!
//! A regular file (or a new one) is written through a temporary file beside
//! it that is renamed into place on success and removed on every error and
//! on SIGINT, SIGTERM and SIGHUP, so a failed or stopped run leaves the old
//! file as it was and nothing else behind. The temporary file has a name
//! of its own (`.NAME.XXXXXX.inbetween-partial`, random) created with
//! `O_CREAT | O_EXCL` ([`tempfile`]), so a link planted in the folder is
//! never followed and two runs to the same `-o` never share one. A
//! symlink given as `-o` is followed: the file it points to is replaced,
//! the link kept.
//! A FIFO or a device (`-o /dev/stdout`, a named pipe) is written directly.
//! A closed standard output (`inbetween ... | head -1`) ends the command
//! quietly with status 0.

use inbetween::{Error, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Prints a line to standard output (`?` on the way: a closed standard
/// output ends the command quietly).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::cli::output::say(format_args!($($t)*))?
    };
}
pub(crate) use outln;

static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Whether a write to standard output found it closed (then `main` exits
/// quietly).
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(Ordering::Relaxed)
}

fn stdout_error(e: std::io::Error) -> Error {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        Error::Output("standard output: it was closed".into())
    } else {
        Error::Output(format!("standard output: {e}"))
    }
}

/// Prints to standard output; a closed one is an error that `main` turns
/// into a quiet exit.
pub fn say(args: std::fmt::Arguments) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush())
        .map_err(stdout_error)
}

enum Sink {
    Stdout(BufWriter<std::io::StdoutLock<'static>>),
    /// A temporary file, renamed to `dest` by [`Output::commit`].
    Temp {
        file: BufWriter<tempfile::NamedTempFile>,
        tmp: PathBuf,
        dest: PathBuf,
    },
    /// A FIFO or device, written in place.
    Direct {
        file: BufWriter<File>,
        path: PathBuf,
    },
}

/// An output being written; [`Output::commit`] finishes it. Dropped
/// without a commit (an error on the way), a temporary file is removed.
pub struct Output {
    sink: Option<Sink>,
    /// The name the user gave, for messages.
    shown: String,
}

/// `p` with every symlink in its last component followed (at most 40), so
/// that the file a link points to is the one replaced. A link to nowhere
/// resolves to the path it names.
fn follow_links(p: &Path) -> Result<PathBuf> {
    let mut cur = p.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&cur) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&cur)
                    .map_err(|e| Error::Output(format!("{}: {e}", p.display())))?;
                cur = match cur.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(cur),
        }
    }
    Err(Error::Output(format!(
        "{}: too many levels of symbolic links",
        p.display()
    )))
}

impl Output {
    /// Opens `path`, or standard output for `None`.
    pub fn open(path: Option<&Path>) -> Result<Self> {
        let Some(p) = path else {
            return Ok(Self {
                sink: Some(Sink::Stdout(BufWriter::with_capacity(
                    1 << 16,
                    std::io::stdout().lock(),
                ))),
                shown: "standard output".into(),
            });
        };
        let shown = p.display().to_string();
        let dest = follow_links(p)?;
        let meta = std::fs::metadata(&dest).ok();
        if let Some(m) = &meta {
            if m.is_dir() {
                return Err(Error::Output(format!("{shown}: it is a folder")));
            }
            if !m.is_file() {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&dest)
                    .map_err(|e| Error::Output(format!("{shown}: {e}")))?;
                return Ok(Self {
                    sink: Some(Sink::Direct {
                        file: BufWriter::with_capacity(1 << 16, file),
                        path: dest,
                    }),
                    shown,
                });
            }
        }
        let name = dest
            .file_name()
            .ok_or_else(|| Error::Output(format!("{shown}: not a file name")))?;
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut prefix = std::ffi::OsString::from(".");
        prefix.push(name);
        prefix.push(".");
        // a new file gets the usual 0666 less the umask, a replaced one
        // its own permissions
        #[cfg(unix)]
        let mode = {
            use std::os::unix::fs::PermissionsExt;
            std::fs::Permissions::from_mode(meta.as_ref().map_or(0o666, |m| m.permissions().mode()))
        };
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".inbetween-partial");
        #[cfg(unix)]
        builder.permissions(mode);
        let file = builder.tempfile_in(&dir).map_err(|e| {
            Error::Output(format!(
                "{shown}: cannot create a temporary file in {} beside it ({e})",
                dir.display()
            ))
        })?;
        let tmp = file.path().to_path_buf();
        partials::add(&tmp);
        Ok(Self {
            sink: Some(Sink::Temp {
                file: BufWriter::with_capacity(1 << 16, file),
                tmp,
                dest,
            }),
            shown,
        })
    }

    /// Writes `bytes`.
    pub fn write(&mut self, bytes: &[u8]) -> Result<()> {
        let shown = &self.shown;
        match &mut self.sink {
            Some(Sink::Stdout(w)) => w.write_all(bytes).map_err(stdout_error),
            Some(Sink::Temp { file, .. }) => file
                .write_all(bytes)
                .map_err(|e| Error::Output(format!("{shown}: {e}"))),
            Some(Sink::Direct { file, .. }) => file
                .write_all(bytes)
                .map_err(|e| Error::Output(format!("{shown}: {e}"))),
            None => Ok(()),
        }
    }

    /// Flushes and, for a temporary file, renames it into place.
    pub fn commit(mut self) -> Result<()> {
        let shown = self.shown.clone();
        match self.sink.take() {
            Some(Sink::Stdout(mut w)) => w.flush().map_err(stdout_error),
            Some(Sink::Direct { mut file, path }) => file
                .flush()
                .map_err(|e| Error::Output(format!("{}: {e}", path.display()))),
            Some(Sink::Temp { file, tmp, dest }) => {
                let done = file
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .and_then(|f| f.as_file().sync_all().map(|()| f))
                    .and_then(|f| f.persist(&dest).map(drop).map_err(|e| e.error));
                partials::remove(&tmp);
                done.map_err(|e| {
                    let _ = std::fs::remove_file(&tmp);
                    Error::Output(format!("{shown}: {e}"))
                })
            }
            None => Ok(()),
        }
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        // (the NamedTempFile removes its file as it drops)
        if let Some(Sink::Temp { tmp, .. }) = self.sink.take() {
            partials::remove(&tmp);
        }
    }
}

/// The temporary files being written, removed by [`partials::on_signals`]'s
/// handler when SIGINT, SIGTERM or SIGHUP stops the command.
pub mod partials {
    use std::path::{Path, PathBuf};
    use std::sync::Mutex;

    static OPEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

    pub(super) fn add(p: &Path) {
        if let Ok(mut v) = OPEN.lock() {
            v.push(p.to_path_buf());
        }
    }

    pub(super) fn remove(p: &Path) {
        if let Ok(mut v) = OPEN.lock() {
            v.retain(|q| q != p);
        }
    }

    /// Installs the handler (once, at start-up): it removes every
    /// temporary file still open and exits with 128 + 2 (the status a
    /// shell gives a command stopped by a signal, for SIGINT).
    pub fn on_signals() {
        let _ = ctrlc::set_handler(|| {
            if let Ok(v) = OPEN.lock() {
                for p in v.iter() {
                    let _ = std::fs::remove_file(p);
                }
            }
            std::process::exit(130);
        });
    }
}

/// Writes `bytes` to `path` (or standard output) in one go: see [`Output`].
pub fn emit_bytes(path: Option<&Path>, bytes: &[u8]) -> Result<()> {
    let mut out = Output::open(path)?;
    out.write(bytes)?;
    out.commit()
}

/// Writes `text` to `path` (see [`Output`]: nothing is left behind on
/// error), or to standard output.
pub fn emit(path: Option<&Path>, text: &str) -> Result<()> {
    emit_bytes(path, text.as_bytes())
}
