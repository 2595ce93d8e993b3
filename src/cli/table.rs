//! Times to evaluate at, and tables of rows streamed to an [`Output`] in
//! CSV or JSON, chunk by chunk, so that a bake of any length runs in
//! bounded memory.

use super::Format;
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
    let names: Vec<&str> = names.into_iter().collect();
    let mut taken: std::collections::HashSet<String> = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(names.len());
    for (i, n) in names.iter().enumerate() {
        let mut name = n.to_string();
        if names[..i].contains(n) || taken.contains(&name) {
            let mut k = 2;
            loop {
                let candidate = format!("{n}#{k}");
                if !taken.contains(&candidate) && !names.contains(&candidate.as_str()) {
                    name = candidate;
                    break;
                }
                k += 1;
            }
        }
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
}

impl Table {
    /// Starts the table with its header.
    pub fn begin(out: Output, format: Format, cols: &[String]) -> Result<Self> {
        Self::begin_with(out, format, &[], cols)
    }

    /// Starts the table with named numbers before it: CSV comment lines
    /// `# name value` above the header, JSON keys beside `"columns"`.
    pub fn begin_with(
        out: Output,
        format: Format,
        meta: &[(&str, f64)],
        cols: &[String],
    ) -> Result<Self> {
        let mut t = Self {
            out,
            format,
            buf: String::with_capacity(1 << 20),
            rows: 0,
            cells: 0,
            time: 0.0,
        };
        match format {
            Format::Csv => {
                for (k, v) in meta {
                    let _ = writeln!(t.buf, "# {k} {v}");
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
        }
        Ok(t)
    }

    /// Starts a row at time `t` (its first cell).
    pub fn row(&mut self, t: f64) {
        match self.format {
            Format::Csv => {}
            Format::Json => self
                .buf
                .push_str(if self.rows == 0 { "\n  [" } else { ",\n  [" }),
        }
        self.rows += 1;
        self.cells = 0;
        self.time = t;
        self.raw(format_args!("{t}"));
    }

    fn raw(&mut self, x: std::fmt::Arguments) {
        if self.cells > 0 {
            self.buf.push_str(match self.format {
                Format::Csv => ",",
                Format::Json => ", ",
            });
        }
        self.cells += 1;
        let _ = self.buf.write_fmt(x);
    }

    /// A cell of a plain number (a frame index, τ).
    pub fn number(&mut self, x: f64) {
        self.raw(format_args!("{x}"));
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
            self.raw(format_args!("{x}"));
        }
        Ok(())
    }

    /// Ends the row; writes out what has gathered once it is large.
    pub fn end_row(&mut self) -> Result<()> {
        match self.format {
            Format::Csv => self.buf.push('\n'),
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
        if self.format == Format::Json {
            self.buf.push_str("\n]}\n");
        }
        self.out.write(self.buf.as_bytes())?;
        self.out.commit()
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
