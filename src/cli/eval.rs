//! `inbetween eval`: every channel of a keyframe or glTF file at a list
//! of times, streamed as a table.

use super::args::{DeviceArgs, OutputArgs, device, pick_gpu};
use super::table::channel_columns;
use super::table::{Table, Times};
use super::{progress, table};
use inbetween::bake::{BakeChannel, Baker};
use inbetween::gltf::{ChannelTracks, GltfAnimation, GltfFile};
use inbetween::json;
use inbetween::{Error, Result, Track};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("when").required(true).args(["samples", "times", "at"])))]
pub(super) struct EvalArgs {
    /// JSON keyframe file, or a glTF 2.0 file (.gltf, .glb).
    pub(super) file: PathBuf,
    /// glTF: the animation to evaluate, by name or index (needed when the
    /// file has several).
    #[arg(long)]
    pub(super) animation: Option<String>,
    #[command(flatten)]
    pub(super) gltf: super::gltf::GltfArgs,
    /// N evenly spaced times over the file's key range (the last on the last
    /// key); at most 10^9, written as they are computed.
    #[arg(long)]
    pub(super) samples: Option<usize>,
    /// Times A, A+STEP, ... up to B, written A:B:STEP (A and B may be negative).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) times: Option<String>,
    /// Explicit times, comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub(super) at: Option<Vec<f64>>,
    /// Also print d/dt of every channel.
    #[arg(long)]
    pub(super) derivative: bool,
    /// glTF: instead of the channels, each joint of a skin as a 3×4 matrix
    /// per time (columns `<joint>/m00 … m23`, row by row): its world
    /// transform, or its skinning matrix (world × inverse bind matrix).
    /// Computed on the CPU in f64 (--device is not used), written as f32.
    #[arg(long, value_enum, conflicts_with = "derivative")]
    pub(super) joints: Option<JointsArg>,
    /// glTF with --joints: the skin, by name or index (needed when the file
    /// has several).
    #[arg(long, requires = "joints")]
    pub(super) skin: Option<String>,
    #[command(flatten)]
    pub(super) out: OutputArgs,
    #[command(flatten)]
    pub(super) dev: DeviceArgs,
}

/// Which matrix of each joint `--joints` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum JointsArg {
    /// The joint's global transform.
    World,
    /// Its skinning matrix: the global transform times its inverse bind
    /// matrix.
    Skin,
}

impl EvalArgs {
    pub(super) fn gltf_options(&self) -> inbetween::gltf::GltfOptions {
        self.gltf.options()
    }
}

pub(super) fn run(a: &EvalArgs) -> Result<()> {
    if super::gltf::is_gltf(&a.file) {
        return eval_gltf(a);
    }
    if a.animation.is_some() || a.joints.is_some() {
        return Err(Error::Usage(format!(
            "{}: --animation and --joints are for glTF files (.gltf, .glb)",
            a.file.display()
        )));
    }
    let doc = json::load(&a.file)?;
    let tracks: Vec<&Track> = doc.clip.channels().collect();
    let rots = &doc.rotations;
    if tracks.is_empty() && rots.is_empty() {
        return Err(Error::Usage(format!(
            "{}: the file has no channels",
            a.file.display()
        )));
    }
    let times = Times::from_args(a.samples, a.times.as_deref(), a.at.as_deref(), || {
        doc.clip
            .range()
            .into_iter()
            .chain(rots.iter().map(|r| r.range()))
            .reduce(|x, y| (x.0.min(y.0), x.1.max(y.1)))
            .unwrap_or((0.0, 0.0))
    })?;
    let gpu = pick_gpu(a.dev.device)?;
    let mut channels: Vec<BakeChannel> = tracks.iter().map(|t| BakeChannel::track(t)).collect();
    channels.extend(rots.iter().map(BakeChannel::rotation));
    let baker = Baker::new(channels, device(gpu.as_ref())).map_err(|e| doc.locate(e))?;
    for name in baker.cpu_only() {
        progress::notice(format_args!(
            "channel '{name}' is a global polynomial; evaluated on the CPU"
        ));
    }
    let names = table::unique_names(
        tracks
            .iter()
            .map(|t| t.name())
            .chain(rots.iter().map(|r| r.name())),
    );
    let mut cols = vec!["t".to_owned()];
    for (t, n) in tracks.iter().zip(&names) {
        channel_columns(&mut cols, n, t.dim(), a.derivative);
    }
    for n in &names[tracks.len()..] {
        cols.extend(["x", "y", "z", "w"].map(|c| format!("{n}.{c}")));
        if a.derivative {
            cols.extend(["wx", "wy", "wz"].map(|c| format!("{n}.{c}")));
        }
    }
    let shape = table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let table = a.out.table(&[], &cols, shape)?;
    let width = tracks.iter().map(|t| t.dim()).sum::<usize>() + 4 * rots.len();
    stream(table, &times, width, a.derivative, &baker)
}

/// Bakes `times` chunk by chunk (about [`table::CHUNK_EVALUATIONS`]
/// components at a time, `width` per time) and writes every channel's
/// values (and derivatives) as a row per time.
pub fn stream(
    mut table: Table,
    times: &Times,
    width: usize,
    derivative: bool,
    baker: &Baker,
) -> Result<()> {
    // a bar for bakes of a second or more (about 10⁶ rows)
    let bar = if times.len() >= 1_000_000 {
        progress::bar(times.len() as u64, "bake", "rows")
    } else {
        indicatif::ProgressBar::hidden()
    };
    for range in times.chunks(table::CHUNK_EVALUATIONS / width.max(1)) {
        bar.inc(range.len() as u64);
        let ts = times.chunk(range);
        let baked = baker.bake(&ts, derivative)?;
        for (k, &t) in ts.iter().enumerate() {
            table.row(t);
            for c in &baked.channels {
                table.cells(&c.name, "value", c.value(k))?;
                if derivative {
                    table.cells(&c.name, "derivative", c.derivative(k))?;
                }
            }
            table.end_row()?;
        }
    }
    bar.finish_and_clear();
    table.finish()
}

/// Every channel of one animation at the times of `a`: columns
/// `node/path.x ...` (weights `node/weights.0 ...`), derivatives `.dx ...`
/// (angular velocity `.wx .wy .wz` for rotations), streamed chunk by chunk.
fn eval_gltf(a: &EvalArgs) -> Result<()> {
    let f = super::gltf::load(&a.file, a.gltf_options())?;
    let anim = super::gltf::pick(&f, &a.file, a.animation.as_deref())?;
    let times = Times::from_args(a.samples, a.times.as_deref(), a.at.as_deref(), || {
        anim.range()
    })?;
    if let Some(which) = a.joints {
        return joints(a, &f, anim, &times, which);
    }
    let gpu = pick_gpu(a.dev.device)?;
    let derivative = a.derivative;
    let mut cols = vec!["t".to_owned()];
    let names: Vec<String> = anim.channels.iter().map(|c| c.name()).collect();
    let names = super::table::unique_names(names.iter().map(String::as_str));
    for (c, n) in anim.channels.iter().zip(&names) {
        cols.extend(c.component_names().iter().map(|s| format!("{n}.{s}")));
        if derivative {
            let d: Vec<String> = match c.tracks {
                ChannelTracks::Rotation(_) => ["wx", "wy", "wz"].map(String::from).to_vec(),
                _ => c
                    .component_names()
                    .iter()
                    .map(|s| format!("d{s}"))
                    .collect(),
            };
            cols.extend(d.iter().map(|s| format!("{n}.{s}")));
        }
    }
    let baker = anim.baker(super::args::device(gpu.as_ref()))?;
    let shape = super::table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let table = a.out.table(&[], &cols, shape)?;
    let width: usize = anim.channels.iter().map(|c| c.components()).sum();
    stream(table, &times, width, derivative, &baker)
}

/// `eval --joints`: per time, each joint of the skin as the top three rows
/// of its matrix (`<joint>/m00 … m23`), the animation's pose clamped to
/// its range, by the f64 reference.
fn joints(
    a: &EvalArgs,
    f: &GltfFile,
    anim: &GltfAnimation,
    times: &Times,
    which: JointsArg,
) -> Result<()> {
    use inbetween::skeleton::{Pose, Skeleton, Space, Wrap};
    let skin = super::gltf::pick_skin(f, &a.file, a.skin.as_deref())?;
    let sk = Skeleton::from_gltf(f, skin)?;
    let space = match which {
        JointsArg::World => Space::World,
        JointsArg::Skin => Space::Skin,
    };
    let names: Vec<&str> = sk.joint_names();
    let names = super::table::unique_names(names.iter().copied());
    let mut cols = vec!["t".to_owned()];
    for n in &names {
        for r in 0..3 {
            for c in 0..4 {
                cols.push(format!("{n}/m{r}{c}"));
            }
        }
    }
    let shape = super::table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let mut table = a.out.table(&[], &cols, shape)?;
    let clip = f
        .animations
        .iter()
        .position(|x| std::ptr::eq(x, anim))
        .unwrap_or(0);
    let j = sk.joints.len().max(1);
    for range in times.chunks((super::table::CHUNK_EVALUATIONS / (12 * j)).max(1)) {
        let ts = times.chunk(range);
        let poses: Vec<Pose> = ts
            .iter()
            .map(|&t| Pose::new(clip, t, Wrap::Clamp))
            .collect();
        let m = sk.joint_matrices_f64(&poses, space)?;
        for (k, &t) in ts.iter().enumerate() {
            table.row(t);
            for (name, row) in names.iter().zip(&m[k * sk.joints.len()..]) {
                table.cells(name, "value", &row.map(|x| x as f32))?;
            }
            table.end_row()?;
        }
    }
    table.finish()
}
