//! `crowd FILE -o crowd.usda`: the crowd as a `UsdGeomPointInstancer`
//! (USDA, Pixar's text format) with time-sampled positions, orientations,
//! scales (from a `size` attribute), `invisibleIds` (particles not alive)
//! and per-instance primvars for the other attributes, one cone as its
//! prototype. Each attribute's time samples gather in a temporary file
//! while the frames are computed once each, then the layer is written:
//! memory is one frame, whatever the number of frames.

use super::output::Output;
use glam::{DQuat, DVec3};
use inbetween::crowd::{CrowdFile, Frames, Particles};
use inbetween::{Error, Result};
use std::io::{BufWriter, Read, Seek, Write};

/// One time-sampled attribute: its declaration and its samples so far.
struct Samples1 {
    decl: String,
    file: BufWriter<std::fs::File>,
}

fn temp_error(e: std::io::Error) -> Error {
    Error::Output(format!(
        "a USD layer: its time samples (a temporary file beside it): {e}"
    ))
}

/// Where the samples gather: unnamed temporary files in the folder of the
/// layer being written (like every output's partial file), not in
/// `$TMPDIR`.
struct Spill<'a> {
    target: &'a std::path::Path,
}

impl Spill<'_> {
    fn folder(&self) -> &std::path::Path {
        match self.target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => std::path::Path::new("."),
        }
    }

    fn error(&self, e: std::io::Error) -> Error {
        Error::Output(format!(
            "{}: a temporary file for its time samples in '{}': {e}",
            self.target.display(),
            self.folder().display()
        ))
    }
}

impl Samples1 {
    fn new(decl: String, spill: &Spill) -> Result<Self> {
        let file = tempfile::tempfile_in(spill.folder()).map_err(|e| spill.error(e))?;
        Ok(Self {
            decl,
            file: BufWriter::new(file),
        })
    }

    /// The samples at time code `code`: `items` written by `f` each.
    fn frame(&mut self, code: usize, items: impl Iterator<Item = String>) -> Result<()> {
        let w = &mut self.file;
        write!(w, "            {code}: [").map_err(temp_error)?;
        for (k, s) in items.enumerate() {
            if k > 0 {
                w.write_all(b", ").map_err(temp_error)?;
            }
            w.write_all(s.as_bytes()).map_err(temp_error)?;
        }
        w.write_all(b"],\n").map_err(temp_error)
    }

    /// The attribute with its samples into `out`.
    fn finish(self, out: &mut Output) -> Result<()> {
        let mut f = self
            .file
            .into_inner()
            .map_err(|e| temp_error(e.into_error()))?;
        f.rewind().map_err(temp_error)?;
        out.write(format!("        {}.timeSamples = {{\n", self.decl).as_bytes())?;
        let mut buf = vec![0u8; 1 << 20];
        loop {
            let n = f.read(&mut buf).map_err(temp_error)?;
            if n == 0 {
                break;
            }
            out.write(&buf[..n])?;
        }
        out.write(b"        }\n")
    }
}

/// The rotation taking the cone's axis (+X) to `heading` and its +Y to
/// `up` made perpendicular to the heading (identity for a zero heading;
/// any perpendicular where the heading is along `up`).
fn orientation(heading: DVec3, up: DVec3) -> DQuat {
    let f = heading.normalize_or_zero();
    if f == DVec3::ZERO {
        return DQuat::IDENTITY;
    }
    let u = up - up.dot(f) * f;
    let u = if u.length() < 1e-9 {
        f.any_orthonormal_vector()
    } else {
        u.normalize()
    };
    DQuat::from_mat3(&glam::DMat3::from_cols(f, u, f.cross(u))).normalize()
}

/// `x` in USDA (the shortest text that reads back as the same f32).
fn num(x: f32) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "0".into()
    }
}

/// Writes the crowd of `cf`, each frame of `frames` (time codes 0, 1, …,
/// at `fps` a second), to `out`.
pub fn write<I: Iterator<Item = f64>>(
    cf: &CrowdFile,
    fps: f64,
    target: &std::path::Path,
    frames: Frames<'_, I>,
) -> Result<()> {
    let spill = Spill { target };
    let mut out = Output::open(Some(target))?;
    let crowd = &cf.crowd;
    let n = crowd.agents().len();
    let up = crowd.up();
    // 2-D paths lie in the XY plane: their up is +Z (and the stage's,
    // when every path is)
    let flat: Vec<bool> = crowd.paths().iter().map(|t| t.dim() < 3).collect();
    let z_up = flat.iter().all(|&f| f) || up.z.abs() >= up.y.abs();
    let size = cf
        .attributes
        .iter()
        .position(|a| a.name == "size" && a.dim == 1);
    let mut positions = Samples1::new("point3f[] positions".into(), &spill)?;
    let mut orientations = Samples1::new("quath[] orientations".into(), &spill)?;
    let mut scales = match size {
        Some(_) => Some(Samples1::new("float3[] scales".into(), &spill)?),
        None => None,
    };
    let mut invisible = match cf.has_particles() {
        true => Some(Samples1::new("int64[] invisibleIds".into(), &spill)?),
        false => None,
    };
    let mut primvars = primvars(cf, size, &spill)?;
    // (where `size` is among a particle's attribute numbers)
    let size_at: Option<usize> = size.map(|k| cf.attributes[..k].iter().map(|a| a.dim).sum());
    // (how many frames, and the first one's time)
    let (mut count, mut t0) = (0usize, 0.0);
    for frame in frames {
        let frame = frame?;
        let f = frame.index;
        if f == 0 {
            t0 = frame.time;
        }
        count += 1;
        let (s, life) = (frame.samples, frame.particles.unwrap_or_default());
        positions.frame(
            f,
            (0..n).map(|i| {
                let v = s.values[i];
                format!("({}, {}, {})", num(v[0]), num(v[1]), num(v[2]))
            }),
        )?;
        orientations.frame(
            f,
            (0..n).map(|i| {
                let d = s.derivs[i];
                let h = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
                let u = if flat[crowd.agents()[i].path as usize] {
                    DVec3::Z
                } else {
                    up
                };
                let q = orientation(h, u);
                format!(
                    "({}, {}, {}, {})",
                    q.w as f32, q.x as f32, q.y as f32, q.z as f32
                )
            }),
        )?;
        particle_frame(
            f,
            &life,
            (&mut scales, size_at),
            &mut invisible,
            &mut primvars,
        )?;
    }
    let head = stage_head(n, count, t0, fps, z_up);
    out.write(head.as_bytes())?;
    positions.finish(&mut out)?;
    orientations.finish(&mut out)?;
    if let Some(s) = scales {
        s.finish(&mut out)?;
    }
    if let Some(s) = invisible {
        s.finish(&mut out)?;
    }
    for (_, _, pv) in primvars {
        let decl = pv.decl.clone();
        out.write(
            format!("        {decl} (\n            interpolation = \"vertex\"\n        )\n")
                .as_bytes(),
        )?;
        pv.finish(&mut out)?;
    }
    out.write(
        br#"
        def Scope "Prototypes"
        {
            def Cone "Arrow"
            {
                uniform token axis = "X"
                double height = 1
                double radius = 0.25
            }
        }
    }
}
"#,
    )?;
    out.commit()
}

/// One primvar per attribute but `size` (the instancer's scales): its
/// offset in a particle's attributes, its components and its samples,
/// named as a USD identifier (letters, digits, _; not a digit first),
/// distinct from the others'.
fn primvars(
    cf: &CrowdFile,
    size: Option<usize>,
    spill: &Spill,
) -> Result<Vec<(usize, usize, Samples1)>> {
    let types = ["float", "float2", "float3", "float4"];
    let mut primvars: Vec<(usize, usize, Samples1)> = vec![];
    let mut at = 0;
    let mut taken = std::collections::HashSet::new();
    for (k, a) in cf.attributes.iter().enumerate() {
        if Some(k) != size {
            let mut name: String = a
                .name
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                .collect();
            if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit()) {
                name.insert(0, '_');
            }
            let base = name.clone();
            let mut i = 2;
            while !taken.insert(name.clone()) {
                name = format!("{base}_{i}");
                i += 1;
            }
            let decl = format!("{}[] primvars:{name}", types[a.dim - 1]);
            primvars.push((at, a.dim, Samples1::new(decl, spill)?));
        }
        at += a.dim;
    }
    Ok(primvars)
}

/// The layer's metadata and the point instancer's opening: `n` agents,
/// `count` frames from `t0` at `fps`, up +Z or +Y.
fn stage_head(n: usize, count: usize, t0: f64, fps: f64, z_up: bool) -> String {
    let last = count.saturating_sub(1);
    format!(
        r#"#usda 1.0
(
    defaultPrim = "Crowd"
    doc = "inbetween {version}: {n} agents, {frames} frames from t = {t0} s"
    endTimeCode = {last}
    framesPerSecond = {fps}
    metersPerUnit = 1
    startTimeCode = 0
    timeCodesPerSecond = {fps}
    upAxis = "{axis}"
)

def Xform "Crowd"
{{
    def PointInstancer "Agents"
    {{
        int64[] ids = [{ids}]
        int[] protoIndices = [{protos}]
        rel prototypes = </Crowd/Agents/Prototypes/Arrow>
"#,
        version = env!("CARGO_PKG_VERSION"),
        frames = count,
        axis = if z_up { "Z" } else { "Y" },
        ids = (0..n).map(|i| i.to_string()).collect::<Vec<_>>().join(", "),
        protos = vec!["0"; n].join(", "),
    )
}

/// Frame `f`'s particle layers: scales from `size` (at `.1` among a
/// particle's attribute numbers; 1 where dead), the ids not alive, and
/// every other attribute's primvar.
fn particle_frame(
    f: usize,
    life: &Particles,
    scales: (&mut Option<Samples1>, Option<usize>),
    invisible: &mut Option<Samples1>,
    primvars: &mut [(usize, usize, Samples1)],
) -> Result<()> {
    let n = life.alive.len();
    if let (Some(sc), Some(off)) = scales {
        sc.frame(
            f,
            (0..n).map(|i| {
                let v = life.values[i * life.width + off];
                let v = if v.is_nan() { 1.0 } else { v };
                format!("({0}, {0}, {0})", num(v))
            }),
        )?;
    }
    if let Some(inv) = invisible {
        inv.frame(f, (0..n).filter(|&i| !life.alive[i]).map(|i| i.to_string()))?;
    }
    for (off, dim, pv) in primvars.iter_mut() {
        pv.frame(
            f,
            (0..n).map(|i| {
                let v = &life.values[i * life.width + *off..i * life.width + *off + *dim];
                let c: Vec<String> = v.iter().map(|&x| num(x)).collect();
                if *dim == 1 {
                    c[0].clone()
                } else {
                    format!("({})", c.join(", "))
                }
            }),
        )?;
    }
    Ok(())
}
