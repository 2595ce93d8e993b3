//! The crate's one error type.
//!
//! Every variant names what is wrong and where: the channel (track name), the
//! key index and, for files, the position. Nothing in this crate panics on bad
//! input; it returns one of these.

use std::fmt;

/// Where in a track a problem sits: the channel name and, when it is about one
/// key, that key's index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct At {
    /// Channel (track) name; empty when the track has none.
    pub channel: String,
    /// Key index, when the problem is one key's.
    pub key: Option<usize>,
}

impl At {
    /// A place in channel `channel`, key `key`.
    pub fn key(channel: &str, key: usize) -> Self {
        Self {
            channel: channel.to_owned(),
            key: Some(key),
        }
    }
    /// A place in channel `channel` as a whole.
    pub fn channel(channel: &str) -> Self {
        Self {
            channel: channel.to_owned(),
            key: None,
        }
    }
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "channel '{}'", self.channel)?;
        if let Some(k) = self.key {
            write!(f, ", key {k}")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong, from a key to a GPU.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A key time, value, tangent, handle or parameter is NaN or infinite.
    #[error("{at}: {what} is not finite ({})", Num(*.value))]
    NonFinite {
        /// Where.
        at: At,
        /// Which quantity ("time", "value", "in tangent", ...).
        what: &'static str,
        /// The offending number.
        value: f64,
    },
    /// Key times must increase strictly; this key's time is below its predecessor's.
    #[error("{at}: time {} comes before the previous key's time {}: key times must increase", Num(*.t), Num(*.prev))]
    UnsortedTimes {
        /// Where (the later key).
        at: At,
        /// This key's time.
        t: f64,
        /// The previous key's time.
        prev: f64,
    },
    /// Two consecutive keys share one time.
    #[error("{at}: time {t} repeats the previous key's time: key times must increase strictly")]
    RepeatedTime {
        /// Where (the later key).
        at: At,
        /// The repeated time.
        t: f64,
    },
    /// The interpolant needs more keys than the track has.
    #[error("{at}: {interpolation} needs at least {needed} key(s), the track has {got}")]
    TooFewKeys {
        /// Where.
        at: At,
        /// The interpolant's name.
        interpolation: &'static str,
        /// Keys needed.
        needed: usize,
        /// Keys given.
        got: usize,
    },
    /// A Hermite key lacks the tangent that one of its segments needs.
    #[error("{at}: hermite interpolation needs the {which} tangent here")]
    MissingTangent {
        /// Where.
        at: At,
        /// "in" or "out".
        which: &'static str,
    },
    /// A Bezier key lacks the handle that one of its segments needs.
    #[error("{at}: bezier interpolation needs the {which} handle here")]
    MissingHandle {
        /// Where.
        at: At,
        /// "in" or "out".
        which: &'static str,
    },
    /// A value, tangent or handle has a different number of components than the track.
    #[error("{at}: {what} has {got} component(s), the track has {expected}")]
    DimensionMismatch {
        /// Where.
        at: At,
        /// Which quantity.
        what: &'static str,
        /// The track's component count (that of its first key's value).
        expected: usize,
        /// This one's.
        got: usize,
    },
    /// Values have 1 to 4 components.
    #[error("{at}: a value has {got} components; 1 to 4 are supported")]
    BadDimension {
        /// Where.
        at: At,
        /// Components given.
        got: usize,
    },
    /// The Vandermonde system of a polynomial track is singular to working precision.
    #[error(
        "{at}: the Vandermonde system is singular to working precision (pivot {pivot:e} at column {column}); use barycentric interpolation or fewer keys"
    )]
    SingularSystem {
        /// Where.
        at: At,
        /// Elimination column where it broke down.
        column: usize,
        /// The pivot found there.
        pivot: f64,
    },
    /// A rotation key is not a unit quaternion (to within
    /// [`crate::rotation::UNIT_TOLERANCE`]), or is zero.
    #[error(
        "{at}: the quaternion has length {norm}, not 1; normalise it or load with normalisation on"
    )]
    NotUnit {
        /// Where.
        at: At,
        /// Its length.
        norm: f64,
    },
    /// Two channels of a clip share one name.
    #[error("channel '{0}' appears twice in the clip")]
    DuplicateChannel(String),
    /// A Bezier curve needs at least one control point, all of one dimension.
    #[error("curve '{name}': {why}")]
    BadCurve {
        /// Curve name.
        name: String,
        /// What is wrong.
        why: String,
    },
    /// No GPU adapter could be found.
    #[error(
        "no GPU adapter found ({0}). Any Vulkan, Metal or DX12 driver will do; on headless Linux `apt-get install mesa-vulkan-drivers` gives the lavapipe software rasterizer"
    )]
    NoAdapter(String),
    /// The GPU device could not be created, was lost, or reported an error.
    #[error("GPU: {0}")]
    Gpu(String),
    /// A GPU buffer could not be allocated.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// The track cannot run where it was sent (a global polynomial on the GPU, say).
    #[error("{at}: {why}")]
    Unsupported {
        /// Where.
        at: At,
        /// Why not.
        why: String,
    },
    /// A query time or curve parameter is NaN or infinite.
    #[error("query {query}: time {value} is not finite")]
    NonFiniteQuery {
        /// Query index.
        query: usize,
        /// The value.
        value: f64,
    },
    /// More grid samples per track than the f32 sample index resolves.
    #[error("{samples} samples per track; at most {max} are supported")]
    TooManySamples {
        /// Asked for.
        samples: usize,
        /// The limit.
        max: usize,
    },
    /// A problem in a keyframe file, with its position. `inner` is the
    /// validation error behind it, when there is one (naming channel and key).
    #[error("{file}:{line}:{column}: {message}")]
    File {
        /// File name.
        file: String,
        /// Line, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// What is wrong (with the channel and key index where known).
        message: String,
        /// The validation error, for callers that match on it.
        #[source]
        inner: Option<Box<Error>>,
    },
    /// A glTF file that cannot be imported: what and where (animation,
    /// channel, and the key through `inner` when a track rejected it).
    #[error("{file}: {message}")]
    Gltf {
        /// File name.
        file: String,
        /// What is wrong, naming the animation and channel.
        message: String,
        /// The track validation error behind it, when there is one.
        #[source]
        inner: Option<Box<Error>>,
    },
    /// An input file could not be read: its path, and the I/O error kept
    /// as the source.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the operating system said.
        #[source]
        source: IoError,
    },
    /// A command-line mistake: a flag's value out of its range, a channel
    /// or animation that the file does not have, a flag that does not apply.
    #[error("{0}")]
    Usage(String),
    /// An output could not be written.
    #[error("cannot write {0}")]
    Output(String),
    /// A crowd agent is invalid.
    #[error("agent {agent}: {why}")]
    BadAgent {
        /// Agent index.
        agent: usize,
        /// What is wrong.
        why: String,
    },
    /// A velocity profile's parameters are invalid.
    #[error("velocity profile: {0}")]
    BadProfile(String),
    /// A count (from a flag or a file) that sizes an allocation is past the
    /// stated limit.
    #[error("{what}: {} is more than the limit of {limit}{}", Num(*.count), memory_note(*.bytes))]
    TooLarge {
        /// What is counted, naming the flag or field (`--samples`, say).
        what: String,
        /// The count asked for (f64: it may be past any integer type).
        count: f64,
        /// The limit.
        limit: u64,
        /// The memory it would take, in bytes, when that is what limits it.
        bytes: Option<f64>,
    },
    /// The host could not allocate a buffer (a `try_reserve` failed).
    #[error("out of memory: {what} needs {bytes} bytes")]
    HostMemory {
        /// What the buffer is for.
        what: String,
        /// Its size.
        bytes: u128,
    },
    /// A time (or other number) that the f32 encoding cannot hold: past
    /// [`crate::packed::layout::MAX_TIME`] from its track's start, say.
    #[error("{what} {value} is outside what f32 arithmetic holds (|x| <= {limit:e})")]
    OutOfRange {
        /// What it is, with its index ("query 3: time", "agent 7: start").
        what: String,
        /// The value.
        value: f64,
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// A result that does not fit in f32 (a value or slope past 3.4e38), at
    /// this channel and time.
    #[error("{at}: at time {time} the {what} overflows f32")]
    Overflow {
        /// The channel.
        at: At,
        /// The time.
        time: f64,
        /// "value" or "derivative".
        what: &'static str,
    },
    /// A query names a track or curve that the batch does not have.
    #[error("query {query} names track {track}, the batch has {tracks}")]
    BadQuery {
        /// Query index.
        query: usize,
        /// Track index it names.
        track: usize,
        /// Tracks in the batch.
        tracks: usize,
    },
}

/// The broad class of an [`Error`], for callers that branch on what went
/// wrong rather than on each variant (a tool that reports bad keys in its
/// own UI and retries on the CPU after a GPU failure, say). Errors about a
/// file that wrap a track error are [`ErrorKind::File`]; [`Error::track_error`]
/// reaches the track error inside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// A key, track, curve, profile or agent is invalid, or a channel's
    /// result overflows f32: [`Error::at`] names the channel (and key).
    Track,
    /// A query (time, curve, sample count) is invalid or out of range.
    Query,
    /// A keyframe or glTF file is malformed, with its position.
    File,
    /// No adapter, a device error or GPU memory exhausted: the CPU path
    /// ([`crate::bake::Device::Cpu`]) still works.
    Gpu,
    /// Reading an input or writing an output failed.
    Io,
    /// A command-line mistake.
    Usage,
    /// A size past a stated limit, or host memory exhausted.
    Limit,
}

impl Error {
    /// Where in a track the error sits, for the variants that know.
    pub fn at(&self) -> Option<&At> {
        match self {
            Self::NonFinite { at, .. }
            | Self::UnsortedTimes { at, .. }
            | Self::RepeatedTime { at, .. }
            | Self::TooFewKeys { at, .. }
            | Self::MissingTangent { at, .. }
            | Self::MissingHandle { at, .. }
            | Self::DimensionMismatch { at, .. }
            | Self::BadDimension { at, .. }
            | Self::SingularSystem { at, .. }
            | Self::NotUnit { at, .. }
            | Self::Overflow { at, .. }
            | Self::Unsupported { at, .. } => Some(at),
            _ => None,
        }
    }

    /// The broad class of the error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::NonFinite { .. }
            | Self::UnsortedTimes { .. }
            | Self::RepeatedTime { .. }
            | Self::TooFewKeys { .. }
            | Self::MissingTangent { .. }
            | Self::MissingHandle { .. }
            | Self::DimensionMismatch { .. }
            | Self::BadDimension { .. }
            | Self::SingularSystem { .. }
            | Self::NotUnit { .. }
            | Self::DuplicateChannel(_)
            | Self::BadCurve { .. }
            | Self::Unsupported { .. }
            | Self::BadAgent { .. }
            | Self::BadProfile(_)
            | Self::Overflow { .. } => ErrorKind::Track,
            Self::NonFiniteQuery { .. } | Self::BadQuery { .. } | Self::OutOfRange { .. } => {
                ErrorKind::Query
            }
            Self::File { .. } | Self::Gltf { .. } => ErrorKind::File,
            Self::NoAdapter(_) | Self::Gpu(_) | Self::OutOfMemory(_) => ErrorKind::Gpu,
            Self::Io { .. } | Self::Output(_) => ErrorKind::Io,
            Self::Usage(_) => ErrorKind::Usage,
            Self::TooManySamples { .. } | Self::TooLarge { .. } | Self::HostMemory { .. } => {
                ErrorKind::Limit
            }
        }
    }

    /// The track validation error behind this one: itself when it is of
    /// kind [`ErrorKind::Track`], the error a [`Error::File`] or
    /// [`Error::Gltf`] wraps when there is one, else `None`.
    pub fn track_error(&self) -> Option<&Error> {
        match self {
            Self::File { inner, .. } | Self::Gltf { inner, .. } => {
                inner.as_deref().and_then(Error::track_error)
            }
            e if e.kind() == ErrorKind::Track => Some(e),
            _ => None,
        }
    }

    /// Whether the error is the input's fault (bad file, bad keys, bad
    /// query) rather than the machine's (GPU, I/O): the command-line tool
    /// exits 2 for these and 1 for the others.
    pub fn is_input_error(&self) -> bool {
        !matches!(
            self,
            Self::NoAdapter(_)
                | Self::Gpu(_)
                | Self::OutOfMemory(_)
                | Self::Output(_)
                | Self::HostMemory { .. }
        )
    }
}

/// An [`std::io::Error`] that can live in the crate's `Clone + PartialEq`
/// error: shared, and compared by kind and message.
#[derive(Debug, Clone)]
pub struct IoError(pub std::sync::Arc<std::io::Error>);

impl IoError {
    /// The error's kind.
    pub fn kind(&self) -> std::io::ErrorKind {
        self.0.kind()
    }
}

impl From<std::io::Error> for IoError {
    fn from(e: std::io::Error) -> Self {
        Self(std::sync::Arc::new(e))
    }
}

impl PartialEq for IoError {
    fn eq(&self, o: &Self) -> bool {
        self.0.kind() == o.0.kind() && self.0.to_string() == o.0.to_string()
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for IoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl Error {
    /// [`Error::Io`] for `path`.
    pub fn io(path: &std::path::Path, e: std::io::Error) -> Self {
        Self::Io {
            path: path.display().to_string(),
            source: e.into(),
        }
    }
}

/// A number as people read it: plain, or in e-notation when very large or
/// small (1e300 rather than 301 digits).
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-6..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

fn memory_note(bytes: Option<f64>) -> String {
    match bytes {
        Some(b) => format!(" (it would take {:.1} GB of memory)", b / 1e9),
        None => String::new(),
    }
}

/// Reserves room for `n` more items in `v`, or [`Error::HostMemory`]
/// naming `what` (never an abort).
pub fn try_reserve<T>(v: &mut Vec<T>, n: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(n).map_err(|_| Error::HostMemory {
        what: what.to_owned(),
        bytes: n as u128 * std::mem::size_of::<T>() as u128,
    })
}

/// An empty vector with room for `n` items, or [`Error::HostMemory`].
/// On Linux a room of 4 MiB or more is advised to the kernel for
/// transparent huge pages (as NumPy does for its arrays), so that filling
/// it takes one page fault per 2 MiB, not per 4 KiB (a new 160 MB buffer
/// cost more to fault in than to compute; the advice is only a hint).
pub fn try_vec<T>(n: usize, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    try_reserve(&mut v, n, what)?;
    advise_huge_pages(&mut v);
    Ok(v)
}

/// `madvise(MADV_HUGEPAGE)` on the 2 MiB-aligned part of `v`'s capacity.
#[cfg(target_os = "linux")]
fn advise_huge_pages<T>(v: &mut Vec<T>) {
    const HUGE: usize = 2 << 20;
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if bytes < 2 * HUGE {
        return;
    }
    let start = v.as_mut_ptr() as usize;
    let (lo, hi) = (start.div_ceil(HUGE) * HUGE, (start + bytes) / HUGE * HUGE);
    if hi > lo {
        // SAFETY: [lo, hi) lies inside the vector's own allocation, and
        // MADV_HUGEPAGE changes no contents (only how pages are backed)
        unsafe {
            libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_: &mut Vec<T>) {}

/// `s` with every item set to `T::default()`, as initialised items: for
/// filling a vector's spare capacity chunk by chunk (each chunk first
/// touched by the thread that fills it), then `set_len`.
pub(crate) fn zeroed<T: Copy + Default>(s: &mut [std::mem::MaybeUninit<T>]) -> &mut [T] {
    s.fill(std::mem::MaybeUninit::new(T::default()));
    // SAFETY: every item was just initialised, and `MaybeUninit<T>` has
    // the layout of `T`
    unsafe { &mut *(s as *mut [std::mem::MaybeUninit<T>] as *mut [T]) }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Where the relative path `rel` (a glTF buffer URI, a crowd file's
/// reference; `what` names it in messages, `whose` the folder) leads from
/// `dir`, canonicalised. Unless `anywhere`: only a relative path without a
/// scheme, and only to a place inside `dir` (symlinks followed first).
pub(crate) fn resolve_inside(
    dir: &std::path::Path,
    rel: &str,
    anywhere: bool,
    what: &str,
    whose: &str,
) -> std::result::Result<std::path::PathBuf, String> {
    let dir = if dir.as_os_str().is_empty() {
        std::path::Path::new(".")
    } else {
        dir
    };
    let path = std::path::Path::new(rel);
    let scheme = rel
        .split_once(':')
        .is_some_and(|(s, _)| !s.is_empty() && !s.contains(['/', '\\']));
    if !anywhere && (scheme || path.has_root() || rel.starts_with(['/', '\\'])) {
        return Err(format!(
            "{what} '{rel}' is not a path relative to {whose} folder (absolute paths and schemes are refused)"
        ));
    }
    let joined = dir.join(path);
    let real = joined
        .canonicalize()
        .map_err(|e| format!("'{}': {e}", joined.display()))?;
    if !anywhere {
        let root = dir
            .canonicalize()
            .map_err(|e| format!("{whose} folder '{}': {e}", dir.display()))?;
        if !real.starts_with(&root) {
            return Err(format!(
                "{what} '{rel}' leads out of {whose} folder (to '{}'); only files inside it are read",
                real.display()
            ));
        }
    }
    Ok(real)
}
