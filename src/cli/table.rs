//! Times to evaluate at, and tables of rows streamed to an [`Output`] in
//! CSV or JSON, chunk by chunk, so that a bake of any length runs in
//! bounded memory.

use super::args::{Format, OutputArgs};
use super::output::Output;
use inbetween::{At, Error, Result};
use std::fmt::Write as _;
use std::ops::Range;

/// The most rows `eval` and `sample` write (a billion: tens of gigabytes
/// of text). Rows are evaluated and written in chunks, so memory does not
/// grow with the count.
pub const MAX_ROWS: u64 = 1_000_000_000;

/// Evaluations per chunk while streaming (times × channels): the memory
/// bound of a bake is about 200 bytes per evaluation of a chunk, ~100 MB.
pub const CHUNK_EVALUATIONS: usize = 1 << 19;

/// Output times, produced on demand.
#[derive(Debug, Clone, PartialEq)]
pub enum Times {
    /// `n` evenly spaced times over `[t0, tn]`, the last exactly `tn`.
    Grid { t0: f64, tn: f64, n: usize },
    /// `a + i·step` for `i < n`.
    Step { a: f64, step: f64, n: usize },
    /// Explicit times.
    List(Vec<f64>),
}

/// A count from flag `flag` checked against [`MAX_ROWS`].
pub fn check_rows(flag: &str, count: f64) -> Result<usize> {
    if count.is_nan() || count > MAX_ROWS as f64 {
        return Err(Error::TooLarge {
            what: format!("{flag} (rows of output)"),
            count,
            limit: MAX_ROWS,
            bytes: None,
        });
    }
    Ok(count as usize)
}

impl Times {
    /// From `--samples N` over `range()`, `--times A:B:STEP` or `--at`.
    pub fn from_args(
        samples: Option<usize>,
        times: Option<&str>,
        at: Option<&[f64]>,
        range: impl FnOnce() -> (f64, f64),
    ) -> Result<Self> {
        let t = if let Some(n) = samples {
            let n = check_rows("--samples", n as f64)?;
            let (t0, tn) = range();
            Self::Grid { t0, tn, n }
        } else if let Some(spec) = times {
            parse_times(spec)?
        } else {
            Self::List(at.unwrap_or_default().to_vec())
        };
        if let Self::List(v) = &t {
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(Error::NonFiniteQuery {
                    query: i,
                    value: *x,
                });
            }
        }
        Ok(t)
    }

    /// How many.
    pub fn len(&self) -> usize {
        match self {
            Self::Grid { n, .. } | Self::Step { n, .. } => *n,
            Self::List(v) => v.len(),
        }
    }

    /// Time `i`.
    pub fn at(&self, i: usize) -> f64 {
        match *self {
            Self::Grid { t0, tn, n } => {
                if n > 1 && i + 1 == n {
                    tn
                } else if n > 1 {
                    t0 + (tn - t0) * i as f64 / (n - 1) as f64
                } else {
                    t0
                }
            }
            Self::Step { a, step, .. } => a + i as f64 * step,
            Self::List(ref v) => v[i],
        }
    }

    /// Every time, in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + Clone + '_ {
        (0..self.len()).map(|i| self.at(i))
    }

    /// Times `r`.
    pub fn chunk(&self, r: Range<usize>) -> Vec<f64> {
        r.map(|i| self.at(i)).collect()
    }

    /// Consecutive ranges of at most `per` times covering them all.
    pub fn chunks(&self, per: usize) -> impl Iterator<Item = Range<usize>> + use<> {
        let (n, per) = (self.len(), per.max(1));
        (0..n.div_ceil(per)).map(move |c| c * per..((c + 1) * per).min(n))
    }
}

/// Parses `A:B:STEP` (A, B may be negative).
pub fn parse_times(spec: &str) -> Result<Times> {
    let bad = || {
        Error::Usage(format!(
            "--times {spec}: expected A:B:STEP with finite A <= B and STEP > 0"
        ))
    };
    let p: Vec<f64> = spec
        .split(':')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad())?;
    let [a, b, step] = p[..] else {
        return Err(bad());
    };
    if !(a.is_finite() && b.is_finite() && step.is_finite() && step > 0.0 && a <= b) {
        return Err(bad());
    }
    // the count in f64 first: (b − a)/step may be past any integer
    let n = ((b - a) / step + 1e-9).floor() + 1.0;
    let n = check_rows(&format!("--times {spec}"), n)?;
    Ok(Times::Step { a, step, n })
}

/// The CSV header line of `cols` (RFC 4180: a name with a comma, a quote
/// or a line break is quoted, its quotes doubled), newline included.
pub fn csv_header(cols: &[String]) -> Result<String> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(vec![]);
    w.write_record(cols)
        .map_err(|e| Error::Output(format!("CSV header: {e}")))?;
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Output(format!("CSV header: {e}")))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Channel names made unique for column headers: the first of a name
/// keeps it, the N-th after it becomes `name#N` (N = 2, 3, ...), skipping
/// any `name#N` that another channel already has.
pub fn unique_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    use std::collections::{HashMap, HashSet};
    let names: Vec<&str> = names.into_iter().collect();
    // sets, so that 10^5 channels take linear time
    let given: HashSet<&str> = names.iter().copied().collect();
    let mut seen: HashSet<&str> = HashSet::new();
    let mut taken: HashSet<String> = HashSet::new();
    // per name, the suffix to try next (those below it are taken or given)
    let mut next: HashMap<&str, usize> = HashMap::new();
    let mut out = Vec::with_capacity(names.len());
    for &n in &names {
        let name = if seen.insert(n) && !taken.contains(n) {
            n.to_owned()
        } else {
            let k = next.entry(n).or_insert(2);
            loop {
                let candidate = format!("{n}#{k}");
                *k += 1;
                if !taken.contains(&candidate) && !given.contains(candidate.as_str()) {
                    break candidate;
                }
            }
        };
        taken.insert(name.clone());
        out.push(name);
    }
    out
}

/// Rows written as they come: CSV, or JSON `{"columns": [...], "rows":
/// [[...], ...]}`. Every number is checked: a result that overflowed f32
/// is an error naming the channel and time (so JSON output is always
/// valid JSON).
pub struct Table {
    out: Output,
    format: Format,
    buf: String,
    rows: usize,
    cells: usize,
    time: f64,
    npy: Option<Npy>,
}

/// The row count and how many leading columns are f64 (times, frame
/// numbers, τ; the rest are f32 values): what an `.npy` header states
/// before the first row.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    pub rows: usize,
    pub f64_columns: usize,
}

/// A row of an `.npy` structured array: its cells, written as the
/// dtype's fields say (`<f8` or `<f4`).
struct NpyRow(Vec<f64>);

/// Writes an [`NpyRow`] field by field.
struct NpyRowWriter {
    wide: Vec<bool>,
}

impl npyz::TypeWrite for NpyRowWriter {
    type Value = NpyRow;
    fn write_one<W: std::io::Write>(&self, mut w: W, row: &NpyRow) -> std::io::Result<()> {
        for (x, &wide) in row.0.iter().zip(&self.wide) {
            if wide {
                w.write_all(&x.to_le_bytes())?;
            } else {
                w.write_all(&(*x as f32).to_le_bytes())?;
            }
        }
        Ok(())
    }
}

impl npyz::Serialize for NpyRow {
    type TypeWriter = NpyRowWriter;
    fn writer(dtype: &npyz::DType) -> std::result::Result<NpyRowWriter, npyz::DTypeError> {
        let npyz::DType::Record(fields) = dtype else {
            return Err(npyz::DTypeError::custom("a row is a structured array"));
        };
        let wide = fields
            .iter()
            .map(|f| match &f.dtype {
                npyz::DType::Plain(t) if t.to_string() == "<f8" => Ok(true),
                npyz::DType::Plain(t) if t.to_string() == "<f4" => Ok(false),
                _ => Err(npyz::DTypeError::custom("fields are <f8 or <f4")),
            })
            .collect::<std::result::Result<_, _>>()?;
        Ok(NpyRowWriter { wide })
    }
}

/// A byte buffer the npy writer fills and the table empties into its output.
#[derive(Clone, Default)]
struct Shared(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);

impl std::io::Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

struct Npy {
    /// npyz's writer, or `None` where the header is ours (see
    /// [`npy_long_header`]) and the rows go straight into `bytes`
    writer: Option<npyz::NpyWriter<NpyRow, Shared>>,
    raw: NpyRowWriter,
    bytes: Shared,
    row: NpyRow,
    /// rows the header states, and rows written
    rows: (usize, usize),
}

/// The `.npy` header of a structured array (fields `cols`, the first
/// `f64_columns` `<f8`, the rest `<f4`; `rows` rows) where its text is too
/// long for format version 1.0's 2-byte length (npyz 0.8 and 0.9 assert
/// there instead of moving on) or a name holds a control character (npyz
/// writes it raw, which NumPy cannot parse): version 2.0 with a 4-byte
/// length, or 3.0 where a name is not ASCII, as NumPy writes them. `None`
/// where version 1.0 with plain names does (npyz writes those). The names are written as JSON strings,
/// which are Python string literals too (NumPy reads the header with
/// `ast.literal_eval`).
fn npy_long_header(cols: &[String], f64_columns: usize, rows: usize) -> Option<Vec<u8>> {
    let mut text = String::from("{'descr': [");
    for (i, c) in cols.iter().enumerate() {
        let ty = if i < f64_columns { "<f8" } else { "<f4" };
        let name = serde_json::to_string(c).unwrap_or_default();
        let _ = write!(text, "({name}, '{ty}'), ");
    }
    let _ = write!(text, "], 'fortran_order': False, 'shape': ({rows},), }}");
    // (1.0 below 64 KiB, with room for npyz's own spelling and padding;
    // ours where a name holds a control character, which npyz writes raw)
    let plain = cols
        .iter()
        .all(|c| c.bytes().all(|b| (0x20..0x7f).contains(&b)));
    if plain && text.len() + 1024 <= u16::MAX as usize {
        return None;
    }
    let version = if text.is_ascii() { 2u8 } else { 3u8 };
    // magic (6), version (2), length (4), then the text padded with spaces
    // and a newline to a multiple of 64 in all
    let pad = 63 - (12 + text.len()) % 64;
    text.extend(std::iter::repeat_n(' ', pad));
    text.push('\n');
    let mut out = vec![0x93];
    out.extend_from_slice(b"NUMPY");
    out.extend_from_slice(&[version, 0]);
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    Some(out)
}

fn npy_error(e: std::io::Error) -> Error {
    Error::Output(format!(".npy: {e}"))
}

impl Table {
    /// Starts the table with its header, and named numbers before it: CSV comment lines
    /// `# name value` above the header, JSON keys beside `"columns"`
    /// (`.npy` has no place for them). `.npy`: one structured array of
    /// `shape.rows` rows whose fields are the columns, the first
    /// `shape.f64_columns` `<f8`, the others `<f4`.
    pub fn begin_with(
        out: Output,
        format: Format,
        meta: &[(&str, f64)],
        cols: &[String],
        shape: Shape,
    ) -> Result<Self> {
        // one rule for every format: a column whose name another has
        // already (a channel named `t`, a 1-component `a.x` beside a 3-D
        // `a`) gets `#2`, `#3`, ... (NumPy refuses a structured array with
        // two fields of one name)
        let cols = &unique_names(cols.iter().map(String::as_str));
        let mut t = Self {
            out,
            format,
            buf: String::with_capacity(1 << 20),
            rows: 0,
            cells: 0,
            time: 0.0,
            npy: None,
        };
        match format {
            Format::Csv => {
                for (k, v) in meta {
                    // (round-trip digits; an exponent where plain digits
                    // would run to hundreds, as for 1e-300)
                    let plain = *v == 0.0 || (1e-5..1e16).contains(&v.abs()) || !v.is_finite();
                    if plain {
                        let _ = writeln!(t.buf, "# {k} {v}");
                    } else {
                        let _ = writeln!(t.buf, "# {k} {v:e}");
                    }
                }
                t.buf.push_str(&csv_header(cols)?);
            }
            Format::Json => {
                let quoted: Vec<String> = cols
                    .iter()
                    .map(|c| serde_json::to_string(c).unwrap_or_default())
                    .collect();
                t.buf.push('{');
                for (k, v) in meta {
                    let _ = write!(
                        t.buf,
                        "{}: {}, ",
                        serde_json::json!(k),
                        serde_json::json!(v)
                    );
                }
                let _ = write!(t.buf, "\"columns\": [{}],\n \"rows\": [", quoted.join(", "));
            }
            Format::Npy => {
                use npyz::WriterBuilder;
                let fields = cols
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let ty = if i < shape.f64_columns { "<f8" } else { "<f4" };
                        Ok(npyz::Field {
                            name: c.clone(),
                            dtype: npyz::DType::Plain(
                                ty.parse()
                                    .map_err(|e| Error::Output(format!(".npy dtype: {e}")))?,
                            ),
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                let bytes = Shared::default();
                let raw = NpyRowWriter {
                    wide: (0..cols.len()).map(|i| i < shape.f64_columns).collect(),
                };
                let writer = match npy_long_header(cols, shape.f64_columns, shape.rows) {
                    Some(header) => {
                        bytes.0.borrow_mut().extend_from_slice(&header);
                        None
                    }
                    None => Some(
                        npyz::WriteOptions::new()
                            .dtype(npyz::DType::Record(fields))
                            .shape(&[shape.rows as u64])
                            .writer(bytes.clone())
                            .begin_nd()
                            .map_err(npy_error)?,
                    ),
                };
                t.npy = Some(Npy {
                    writer,
                    raw,
                    bytes,
                    row: NpyRow(Vec::with_capacity(cols.len())),
                    rows: (shape.rows, 0),
                });
            }
        }
        Ok(t)
    }

    /// Starts a row at time `t` (its first cell).
    pub fn row(&mut self, t: f64) {
        match self.format {
            Format::Csv | Format::Npy => {}
            Format::Json => self
                .buf
                .push_str(if self.rows == 0 { "\n  [" } else { ",\n  [" }),
        }
        self.rows += 1;
        self.cells = 0;
        self.time = t;
        if let Some(n) = &mut self.npy {
            n.row.0.clear();
            n.row.0.push(t);
        }
        self.raw(format_args!("{t}"));
    }

    /// The time that errors of this row's cells name (where its first
    /// cell is not the time).
    pub fn time(&mut self, t: f64) {
        self.time = t;
    }

    fn raw(&mut self, x: std::fmt::Arguments) {
        if self.npy.is_some() {
            return;
        }
        if self.cells > 0 {
            self.buf.push_str(match self.format {
                Format::Csv | Format::Npy => ",",
                Format::Json => ", ",
            });
        }
        self.cells += 1;
        let _ = self.buf.write_fmt(x);
    }

    /// A cell of a plain number (a frame index, τ).
    pub fn number(&mut self, x: f64) {
        if let Some(n) = &mut self.npy {
            n.row.0.push(x);
        }
        self.raw(format_args!("{x}"));
    }

    /// `k` cells without a value: NaN in CSV and npy, null in JSON.
    pub fn missing(&mut self, k: usize) {
        for _ in 0..k {
            if let Some(n) = &mut self.npy {
                n.row.0.push(f64::NAN);
            }
            match self.format {
                Format::Json => self.raw(format_args!("null")),
                _ => self.raw(format_args!("NaN")),
            }
        }
    }

    /// The cells `xs` of `channel` ("value" or "derivative" says which for
    /// the error).
    pub fn cells(&mut self, channel: &str, what: &'static str, xs: &[f32]) -> Result<()> {
        for &x in xs {
            if !x.is_finite() {
                return Err(Error::Overflow {
                    at: At::channel(channel),
                    time: self.time,
                    what,
                });
            }
            if let Some(n) = &mut self.npy {
                n.row.0.push(f64::from(x));
            }
            self.raw(format_args!("{x}"));
        }
        Ok(())
    }

    /// Ends the row; writes out what has gathered once it is large.
    pub fn end_row(&mut self) -> Result<()> {
        if let Some(n) = &mut self.npy {
            match &mut n.writer {
                Some(w) => w.push(&n.row).map_err(npy_error)?,
                None => {
                    use npyz::TypeWrite;
                    n.raw
                        .write_one(&mut *n.bytes.0.borrow_mut(), &n.row)
                        .map_err(npy_error)?
                }
            }
            n.rows.1 += 1;
            let mut b = n.bytes.0.borrow_mut();
            if b.len() >= 1 << 20 {
                self.out.write(&b)?;
                b.clear();
            }
            return Ok(());
        }
        match self.format {
            Format::Csv | Format::Npy => self.buf.push('\n'),
            Format::Json => self.buf.push(']'),
        }
        if self.buf.len() >= 1 << 20 {
            self.out.write(self.buf.as_bytes())?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Closes the table and the output.
    pub fn finish(mut self) -> Result<()> {
        if let Some(n) = self.npy.take() {
            // (an error where fewer rows came than the header states)
            match n.writer {
                Some(w) => w.finish().map_err(npy_error)?,
                None if n.rows.0 != n.rows.1 => {
                    return Err(Error::Output(format!(
                        ".npy: {} rows written where the header states {}",
                        n.rows.1, n.rows.0
                    )));
                }
                None => {}
            }
            let b = n.bytes.0.borrow();
            self.out.write(&b)?;
            return self.out.commit();
        }
        if self.format == Format::Json {
            self.buf.push_str("\n]}\n");
        }
        self.out.write(self.buf.as_bytes())?;
        self.out.commit()
    }
}

impl OutputArgs {
    /// Opens the output and starts a table on it in the chosen format.
    pub(super) fn table(
        &self,
        meta: &[(&str, f64)],
        cols: &[String],
        shape: Shape,
    ) -> Result<Table> {
        Table::begin_with(
            Output::open(self.output.as_deref())?,
            self.format,
            meta,
            cols,
            shape,
        )
    }
}

/// The value (and derivative) columns of one channel called `n` with
/// `dim` components: `n` and `n.d` for one component, else `n.x ...` and
/// `n.dx ...`.
pub(crate) fn channel_columns(cols: &mut Vec<String>, n: &str, dim: usize, derivative: bool) {
    if dim == 1 {
        cols.push(n.to_owned());
    } else {
        cols.extend(
            ["x", "y", "z", "w"][..dim]
                .iter()
                .map(|c| format!("{n}.{c}")),
        );
    }
    if derivative {
        if dim == 1 {
            cols.push(format!("{n}.d"));
        } else {
            cols.extend(
                ["dx", "dy", "dz", "dw"][..dim]
                    .iter()
                    .map(|c| format!("{n}.{c}")),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_names_get_their_occurrence_and_never_collide() {
        let got = unique_names(["a", "b", "a", "a#2", "a"]);
        assert_eq!(got, ["a", "b", "a#3", "a#2", "a#4"]);
        let set: std::collections::HashSet<&String> = got.iter().collect();
        assert_eq!(set.len(), got.len());
        assert_eq!(unique_names(["x", "y"]), ["x", "y"]);
        // many of one name (glTF exporters repeat node names)
        let many = unique_names(std::iter::repeat_n("n", 50_000));
        assert_eq!(many.last().map(String::as_str), Some("n#50000"));
        let set: std::collections::HashSet<&String> = many.iter().collect();
        assert_eq!(set.len(), 50_000);
    }

    #[test]
    fn csv_headers_quote_what_needs_it() {
        let cols = ["t", "hand, left.x", "say \"hi\"", "two\nlines", "plain"].map(String::from);
        let h = csv_header(&cols).unwrap();
        assert_eq!(
            h,
            "t,\"hand, left.x\",\"say \"\"hi\"\"\",\"two\nlines\",plain\n"
        );
    }
}
