//! `inbetween arclength` and `inbetween sample`: arc-length tables of one
//! channel, and positions at constant speed or eased.

use super::args::{Device, DeviceArgs, OutputArgs, pick_gpu};
use super::table;
use super::table::channel_columns;
use clap::ValueEnum;
use inbetween::arclen::{self, Adaptive, ArcTable};
use inbetween::gpu::Gpu;
use inbetween::json::{self, Document};
use inbetween::velocity::{Profile, motion};
use inbetween::{Error, Result, Track};
use std::path::{Path, PathBuf};

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Method {
    Uniform,
    Adaptive,
    Quadrature,
}

#[derive(clap::Args, Debug)]
pub(super) struct ArclengthArgs {
    /// JSON keyframe file.
    pub(super) file: PathBuf,
    /// The channel to measure.
    #[arg(long)]
    pub(super) channel: String,
    /// Table construction (the GPU builds uniform tables; adaptive and
    /// quadrature run on the CPU).
    #[arg(long, value_enum, default_value = "adaptive")]
    pub(super) method: Method,
    /// Table intervals (uniform, quadrature), 1 to 10^7.
    #[arg(long, visible_alias = "samples", default_value_t = 256)]
    pub(super) intervals: usize,
    /// Split threshold of the adaptive method, in length units.
    #[arg(long, default_value_t = 1e-6)]
    pub(super) epsilon: f64,
    /// Absolute accuracy of the quadrature.
    #[arg(long, default_value_t = 1e-9)]
    pub(super) accuracy: f64,
    #[command(flatten)]
    pub(super) out: OutputArgs,
    #[command(flatten)]
    pub(super) dev: DeviceArgs,
}

#[derive(clap::Args, Debug)]
pub(super) struct SampleArgs {
    /// JSON keyframe file.
    pub(super) file: PathBuf,
    /// The channel to move along.
    #[arg(long)]
    pub(super) channel: String,
    /// Number of frames (τ = 0 to 1 inclusive), at most 10^9.
    #[arg(long)]
    pub(super) frames: usize,
    /// constant, ease-sine, or ease:A,B (accelerate until A, decelerate from B).
    #[arg(long, default_value = "constant")]
    pub(super) profile: String,
    /// Intervals of the arc-length table that T(s) is looked up in, 1 to
    /// 10^7, or auto: the fewest (8, 16, ... 4096) that put the frames
    /// within --table-tolerance of the exact constant-speed point with
    /// --newton steps, measured on the channel (written as the output's
    /// table_intervals and table_error).
    #[arg(long, default_value = "1024", value_parser = table_arg)]
    pub(super) table: TableArg,
    /// With --table auto (and only with it): the position error to reach,
    /// as a fraction of the channel's length (1e-6 when not given).
    #[arg(long)]
    pub(super) table_tolerance: Option<f64>,
    /// Newton steps that refine T(s) on the true curve, 0 to 255.
    #[arg(long, default_value_t = 1)]
    pub(super) newton: u32,
    /// Also print the velocity per unit of τ (`<channel>.dx ...`).
    #[arg(long)]
    pub(super) derivative: bool,
    #[command(flatten)]
    pub(super) out: OutputArgs,
    #[command(flatten)]
    pub(super) dev: DeviceArgs,
}

/// `--table`: a number of intervals or `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum TableArg {
    Fixed(usize),
    Auto,
}

fn table_arg(s: &str) -> std::result::Result<TableArg, String> {
    if s == "auto" {
        return Ok(TableArg::Auto);
    }
    s.parse()
        .map(TableArg::Fixed)
        .map_err(|_| format!("'{s}': expected a number of intervals or auto"))
}

pub(super) fn channel<'d>(doc: &'d Document, file: &Path, name: &str) -> Result<&'d Track> {
    doc.clip.channel(name).ok_or_else(|| {
        let names: Vec<&str> = doc.clip.channels().map(|t| t.name()).collect();
        if doc.rotations.iter().any(|r| r.name() == name) {
            return Error::Usage(format!(
                "{}: '{name}' is a rotation; arc length and sampling work on value channels ({names:?})",
                file.display()
            ));
        }
        Error::Usage(format!(
            "{}: no channel '{name}' (the file has {names:?})",
            file.display()
        ))
    })
}

/// The most intervals of an arc-length table from the command line (uniform
/// and quadrature tables: 48 bytes an entry while it is built).
pub const MAX_TABLE_INTERVALS: usize = 10_000_000;

/// A positive, finite number for `flag`.
pub(super) fn positive(flag: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(Error::Usage(format!(
            "{flag} {x}: expected a finite number > 0"
        )))
    }
}

/// `--intervals` / `--table` checked: 1 to [`MAX_TABLE_INTERVALS`].
pub(super) fn table_intervals(flag: &str, k: usize) -> Result<usize> {
    if k == 0 {
        return Err(Error::Usage(format!(
            "{flag} 0: a table needs at least 1 interval"
        )));
    }
    if k > MAX_TABLE_INTERVALS {
        return Err(Error::TooLarge {
            what: format!("{flag} (table intervals)"),
            count: k as f64,
            limit: MAX_TABLE_INTERVALS as u64,
            bytes: Some(k as f64 * 48.0),
        });
    }
    Ok(k)
}

/// Whether the GPU holds a table of `k` intervals (its grid of `k + 1`
/// times: at most [`inbetween::packed::batch::MAX_GRID_SAMPLES`]).
pub(super) fn gpu_table_fits(flag: &str, k: usize) -> std::result::Result<(), String> {
    let max = inbetween::packed::batch::MAX_GRID_SAMPLES - 1;
    if k > max {
        Err(format!(
            "{flag} {k}: the GPU's tables hold at most {max} intervals; the CPU takes more (--device cpu)"
        ))
    } else {
        Ok(())
    }
}

/// The GPU for a stage it can run: `None` for the CPU; `auto` takes the
/// CPU without a word where `gpu_can` is false, `gpu` is then an error
/// that says why.
pub(super) fn pick_gpu_for(
    device: Device,
    gpu_can: std::result::Result<(), String>,
) -> Result<Option<Gpu>> {
    match (device, gpu_can) {
        (Device::Gpu, Err(why)) => Err(Error::Usage(format!("--device gpu: {why}"))),
        (Device::Auto, Err(_)) => Ok(None),
        _ => pick_gpu(device),
    }
}

pub(super) fn arclength(a: &ArclengthArgs) -> Result<()> {
    let accuracy = positive("--accuracy", a.accuracy)?;
    if a.method != Method::Adaptive {
        table_intervals("--intervals", a.intervals)?;
    }
    let doc = json::load(&a.file)?;
    let t = channel(&doc, &a.file, &a.channel)?;
    // the GPU's tables are those that `sample` inverts: true lengths at
    // equal time steps, the f32 twin of `--method quadrature`
    let can = if a.method == Method::Quadrature {
        doc.check_f32()
            .map_err(|_| "the channel's keys do not fit f32".to_owned())
            .and(gpu_table_fits("--intervals", a.intervals))
    } else {
        Err("the GPU builds tables of true lengths only (--method quadrature); uniform and adaptive are the lecture's chord tables, on the CPU".to_owned())
    };
    let gpu = pick_gpu_for(a.dev.device, can)?;
    let (ts, s_len, length): (Vec<f64>, Vec<f64>, f64) = if let Some(g) = &gpu {
        let batch = inbetween::packed::Batch::from_tracks([t])?;
        let up = g.upload(&batch)?;
        let s_len: Vec<f64> = g
            .read_tables(&g.build_tables(&up, a.intervals)?)?
            .into_iter()
            .map(f64::from)
            .collect();
        let grid = ArcTable::uniform_times(t, a.intervals);
        let l = s_len.last().copied().unwrap_or(0.0);
        (grid, s_len, l)
    } else {
        let table = match a.method {
            Method::Uniform => ArcTable::uniform(t, a.intervals),
            Method::Adaptive => {
                let eps = positive("--epsilon", a.epsilon)?;
                let (table, report) = ArcTable::adaptive_report(t, Adaptive::new(eps));
                if report.capped {
                    eprintln!(
                        "inbetween: --epsilon {eps:e} was not reached within the table's cap of {} entries; the entries went where the chords were worst, and the worst chord excess left is {:e}",
                        report.cap, report.worst_excess
                    );
                }
                table
            }
            Method::Quadrature => ArcTable::quadrature(t, a.intervals, accuracy),
        };
        let l = table.length();
        (table.t, table.s_len, l)
    };
    let reference = arclen::length(t, accuracy);
    if t.interpolation() == inbetween::Interpolation::Step && length != reference {
        eprintln!(
            "inbetween: channel '{}' is a step channel: it jumps from key to key, so its table's length ({length}) counts the jumps, while the integral of its speed (reference_length) is {reference}",
            t.name()
        );
    }
    let cols = ["t", "s", "S"].map(String::from);
    let meta = [
        ("length", length),
        ("reference_length", reference),
        ("accuracy", accuracy),
    ];
    let shape = table::Shape {
        rows: ts.len(),
        f64_columns: 3,
    };
    let mut out = a.out.table(&meta, &cols, shape)?;
    for (i, (&ti, &si)) in ts.iter().zip(&s_len).enumerate() {
        out.row(ti);
        out.number(if length > 0.0 {
            si / length
        } else {
            i as f64 / (ts.len().max(2) - 1) as f64
        });
        out.number(si);
        out.end_row()?;
    }
    out.finish()
}

/// Frames written per chunk by `sample` (memory stays bounded).
pub(super) const SAMPLE_CHUNK: usize = 1 << 18;

pub(super) fn sample(a: &SampleArgs) -> Result<()> {
    let frames = table::check_rows("--frames", a.frames as f64)?;
    if let (Some(tol), TableArg::Fixed(k)) = (a.table_tolerance, &a.table) {
        return Err(Error::Usage(format!(
            "--table-tolerance {tol}: the tolerance is what --table auto reaches; --table {k} is a fixed count"
        )));
    }
    let rule = arclen::AutoTable {
        tolerance: positive("--table-tolerance", a.table_tolerance.unwrap_or(1e-6))?,
        ..Default::default()
    };
    let most = match a.table {
        TableArg::Fixed(k) => table_intervals("--table", k)?,
        TableArg::Auto => rule.cap,
    };
    if a.newton > 255 {
        return Err(Error::Usage(format!(
            "--newton {}: at most 255 steps",
            a.newton
        )));
    }
    let doc = json::load(&a.file)?;
    doc.check_f32()?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let profile = Profile::parse(&a.profile)?;
    let gpu = pick_gpu_for(a.dev.device, gpu_table_fits("--table", most))?;
    let (k, meta) = match a.table {
        TableArg::Fixed(k) => (k, vec![]),
        TableArg::Auto => {
            let c = arclen::auto_intervals(t, a.newton as usize, rule)?;
            if c.capped {
                eprintln!(
                    "inbetween: --table auto: {} intervals (the cap) leave {:e} of the length, not --table-tolerance {:e}",
                    c.intervals, c.error, rule.tolerance
                );
            }
            let meta = vec![
                ("table_intervals", c.intervals as f64),
                ("table_error", c.error),
            ];
            (c.intervals, meta)
        }
    };
    let mut cols = vec!["frame".to_owned(), "tau".to_owned()];
    channel_columns(&mut cols, t.name(), t.dim(), a.derivative);
    let shape = table::Shape {
        rows: frames,
        f64_columns: 2,
    };
    let mut out = a.out.table(&meta, &cols, shape)?;
    let tau_of = |f: usize| {
        if frames > 1 {
            f as f64 / (frames - 1) as f64
        } else {
            0.0
        }
    };
    let dim = t.dim();
    if let Some(g) = &gpu {
        let sampler = inbetween::gpu::TrackSampler::new(g, t, k, &profile)?;
        for start in (0..frames).step_by(SAMPLE_CHUNK) {
            let end = (start + SAMPLE_CHUNK).min(frames);
            let got = sampler.sample(g, (start..end).map(tau_of), a.newton, a.derivative)?;
            for (i, f) in (start..end).enumerate() {
                out.row(f as f64);
                out.number(tau_of(f));
                out.cells(t.name(), "value", &got.values[i][..dim])?;
                if a.derivative {
                    out.cells(t.name(), "derivative", &got.derivs[i][..dim])?;
                }
                out.end_row()?;
            }
        }
        return out.finish();
    }
    let arc = ArcTable::arcs(t, k);
    for f in 0..frames {
        let tau = tau_of(f);
        let (p, v) = motion(t, &arc, &profile, tau, a.newton as usize);
        out.row(f as f64);
        out.number(tau);
        out.cells(t.name(), "value", &p.as_vec4().to_array()[..dim])?;
        if a.derivative {
            out.cells(t.name(), "derivative", &v.as_vec4().to_array()[..dim])?;
        }
        out.end_row()?;
    }
    out.finish()
}
