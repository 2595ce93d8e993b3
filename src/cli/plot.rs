//! SVG pictures of keyframe channels and crowd trails.

use inbetween::arclen::{ArcTable, Path as _};
use inbetween::{Error, Result, Track, json};
use std::fmt::Write as _;
use std::path::Path;

const W: f64 = 820.0;
const H: f64 = 420.0;
const PAD: f64 = 48.0;
const DOTS: usize = 24;

/// Maps data bounds to a panel.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    top: f64,
}

impl Frame {
    fn new(points: impl Iterator<Item = (f64, f64)>, top: f64, equal: bool) -> Self {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in points {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        // a flat or empty extent (or a NaN) gets a unit box
        if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
            (x0, x1) = (x0 - 1.0, x0 + 1.0);
        }
        if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
            (y0, y1) = (y0 - 1.0, y0 + 1.0);
        }
        let (mx, my) = (0.04 * (x1 - x0), 0.04 * (y1 - y0));
        (x0, x1, y0, y1) = (x0 - mx, x1 + mx, y0 - my, y1 + my);
        if equal {
            // same scale on both axes, so paths keep their shape
            let sx = (x1 - x0) / (W - 2.0 * PAD);
            let sy = (y1 - y0) / (H - 2.0 * PAD);
            let s = sx.max(sy);
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            let (hx, hy) = (s * (W - 2.0 * PAD) / 2.0, s * (H - 2.0 * PAD) / 2.0);
            (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
        }
        Self {
            x0,
            x1,
            y0,
            y1,
            top,
        }
    }
    fn px(&self, x: f64) -> f64 {
        PAD + (x - self.x0) / (self.x1 - self.x0) * (W - 2.0 * PAD)
    }
    fn py(&self, y: f64) -> f64 {
        self.top + H - PAD - (y - self.y0) / (self.y1 - self.y0) * (H - 2.0 * PAD)
    }
    fn axes(&self, s: &mut String, title: &str, xlabel: &str, ylabel: &str) {
        let _ = writeln!(
            s,
            r##"<rect x="{PAD}" y="{}" width="{}" height="{}" fill="#fbfbfd" stroke="#c8c8d0"/>"##,
            self.top + PAD,
            W - 2.0 * PAD,
            H - 2.0 * PAD
        );
        let _ = writeln!(
            s,
            r#"<text x="{PAD}" y="{}" font-size="15" font-weight="bold">{}</text>"#,
            self.top + 28.0,
            esc(title)
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="11" fill="#666" text-anchor="middle">{} {:.4} … {:.4}</text>"##,
            W / 2.0,
            self.top + H - 14.0,
            esc(xlabel),
            self.x0,
            self.x1
        );
        let _ = writeln!(
            s,
            r##"<text x="14" y="{}" font-size="11" fill="#666" transform="rotate(-90 14 {})" text-anchor="middle">{} {:.4} … {:.4}</text>"##,
            self.top + H / 2.0,
            self.top + H / 2.0,
            esc(ylabel),
            self.y0,
            self.y1
        );
    }
    fn polyline(&self, s: &mut String, pts: &[(f64, f64)], style: &str) {
        let d: Vec<String> = pts
            .iter()
            .map(|&(x, y)| format!("{:.2},{:.2}", self.px(x), self.py(y)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline fill="none" {style} points="{}"/>"#,
            d.join(" ")
        );
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn value_panel(s: &mut String, t: &Track, top: f64) {
    let (a, b) = t.range();
    let span = (b - a).max(1e-9);
    let (lo, hi) = (a - 0.05 * span, b + 0.05 * span);
    let curve: Vec<(f64, f64)> = (0..=400)
        .map(|i| lo + (hi - lo) * i as f64 / 400.0)
        .map(|x| (x, t.eval(x).x))
        .collect();
    let f = Frame::new(curve.iter().copied(), top, false);
    f.axes(
        s,
        &format!(
            "{} ({}, {})",
            t.name(),
            t.interpolation().name(),
            t.extrapolation().name()
        ),
        "t",
        "value",
    );
    f.polyline(s, &curve, r##"stroke="#2b6cb0" stroke-width="2""##);
    for (i, k) in t.keys().iter().enumerate() {
        let _ = writeln!(
            s,
            r##"<circle class="key" cx="{:.2}" cy="{:.2}" r="5" fill="#e53e3e" stroke="white"><title>key {i}: t = {}, v = {}</title></circle>"##,
            f.px(k.t),
            f.py(k.v.x),
            k.t,
            k.v.x
        );
    }
}

fn path_panel(s: &mut String, t: &Track, top: f64) {
    let (a, b) = t.range();
    let curve: Vec<(f64, f64)> = (0..=600)
        .map(|i| t.point(a + (b - a) * i as f64 / 600.0))
        .map(|p| (p.x, p.y))
        .collect();
    // handles: each segment's Bezier control points around its keys
    let mut handles = vec![];
    for seg in t.segments() {
        let x = seg.bezier();
        handles.push(((x[0].x, x[0].y), (x[1].x, x[1].y)));
        handles.push(((x[3].x, x[3].y), (x[2].x, x[2].y)));
    }
    let all = curve
        .iter()
        .copied()
        .chain(handles.iter().flat_map(|&(p, q)| [p, q]));
    let f = Frame::new(all, top, true);
    f.axes(
        s,
        &format!("{} ({}), XY projection", t.name(), t.interpolation().name()),
        "x",
        "y",
    );
    f.polyline(s, &curve, r##"stroke="#2b6cb0" stroke-width="2""##);
    for &((x0, y0), (x1, y1)) in &handles {
        let _ = writeln!(
            s,
            r##"<line class="handle" x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="#999" stroke-dasharray="4 3"/><rect x="{:.2}" y="{:.2}" width="6" height="6" fill="#999"/>"##,
            f.px(x0),
            f.py(y0),
            f.px(x1),
            f.py(y1),
            f.px(x1) - 3.0,
            f.py(y1) - 3.0
        );
    }
    // equal steps in time vs equal steps along the curve
    let table = ArcTable::uniform(t, 1024);
    for i in 0..DOTS {
        let u = i as f64 / (DOTS - 1) as f64;
        let p = t.point(a + (b - a) * u);
        let _ = writeln!(
            s,
            r##"<circle class="time-dot" cx="{:.2}" cy="{:.2}" r="3.5" fill="#3182ce"/>"##,
            f.px(p.x),
            f.py(p.y)
        );
        let q = t.point(table.t_of_s_newton(t, u, 1));
        let _ = writeln!(
            s,
            r##"<circle class="arc-dot" cx="{:.2}" cy="{:.2}" r="6" fill="none" stroke="#dd6b20" stroke-width="2"/>"##,
            f.px(q.x),
            f.py(q.y)
        );
    }
    for (i, k) in t.keys().iter().enumerate() {
        let _ = writeln!(
            s,
            r##"<circle class="key" cx="{:.2}" cy="{:.2}" r="5" fill="#e53e3e" stroke="white"><title>key {i}: t = {}</title></circle>"##,
            f.px(k.v.x),
            f.py(k.v.y),
            k.t
        );
    }
    let _ = writeln!(
        s,
        r##"<g font-size="11"><circle cx="{}" cy="{}" r="3.5" fill="#3182ce"/><text x="{}" y="{}">equal time steps</text><circle cx="{}" cy="{}" r="6" fill="none" stroke="#dd6b20" stroke-width="2"/><text x="{}" y="{}">equal arc length</text></g>"##,
        W - 250.0,
        top + 24.0,
        W - 240.0,
        top + 28.0,
        W - 130.0,
        top + 24.0,
        W - 120.0,
        top + 28.0
    );
}

/// An SVG document of `panels` panels stacked vertically.
fn document(panels: usize, body: &str) -> String {
    let h = H * panels.max(1) as f64;
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{h}\" viewBox=\"0 0 {W} {h}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{body}</svg>\n"
    )
}

/// The picture of one or all channels of a file.
pub fn svg(tracks: &[&Track]) -> String {
    let mut body = String::new();
    for (i, t) in tracks.iter().enumerate() {
        let top = i as f64 * H;
        if t.dim() == 1 {
            value_panel(&mut body, t, top);
        } else {
            path_panel(&mut body, t, top);
        }
    }
    document(tracks.len(), &body)
}

/// The most channels one picture draws (each is a panel of its own).
pub const MAX_CHANNELS: usize = 64;
/// The most pixels of a PNG (400 MB of pixmap).
pub const MAX_PIXELS: u64 = 100_000_000;

/// `inbetween plot`.
pub fn run(file: &Path, out: &Path, channel: Option<&str>) -> Result<()> {
    let doc = json::load(file)?;
    let rotations: Vec<&str> = doc.rotations.iter().map(|r| r.name()).collect();
    let tracks: Vec<&Track> = match channel {
        Some(c) if rotations.contains(&c) => {
            return Err(Error::Usage(format!(
                "{}: '{c}' is a rotation; plot draws value channels",
                file.display()
            )));
        }
        Some(c) => vec![
            doc.clip
                .channel(c)
                .ok_or_else(|| Error::Usage(format!("{}: no channel '{c}'", file.display())))?,
        ],
        None => {
            if !rotations.is_empty() {
                eprintln!(
                    "inbetween: rotation channels {rotations:?} are not drawn (plot draws value channels)"
                );
            }
            doc.clip.channels().collect()
        }
    };
    if tracks.is_empty() {
        return Err(Error::Usage(format!(
            "{}: the file has no channels",
            file.display()
        )));
    }
    if tracks.len() > MAX_CHANNELS {
        return Err(Error::TooLarge {
            what: format!(
                "{}: channels to plot (choose one with --channel)",
                file.display()
            ),
            count: tracks.len() as f64,
            limit: MAX_CHANNELS as u64,
            bytes: None,
        });
    }
    let picture = svg(&tracks);
    if out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        super::emit_bytes(Some(out), &png(&picture)?)
    } else {
        super::emit(Some(out), &picture)
    }
}

/// Renders an SVG document to PNG bytes (resvg, system fonts).
pub fn png(svg: &str) -> Result<Vec<u8>> {
    let mut opt = resvg::usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    // "sans-serif" maps to Arial by default; use what the system has
    let family = db
        .faces()
        .flat_map(|f| f.families.first())
        .map(|(name, _)| name.clone())
        .find(|n| n.contains("Sans"))
        .or_else(|| {
            db.faces()
                .flat_map(|f| f.families.first())
                .map(|(n, _)| n.clone())
                .next()
        });
    if let Some(f) = family {
        db.set_sans_serif_family(f);
    }
    let tree = resvg::usvg::Tree::from_str(svg, &opt)
        .map_err(|e| Error::Output(format!("rendering the picture: {e}")))?;
    let size = tree.size().to_int_size();
    let pixels = size.width() as u64 * size.height() as u64;
    if pixels > MAX_PIXELS {
        return Err(Error::TooLarge {
            what: format!("PNG of {} x {} pixels", size.width(), size.height()),
            count: pixels as f64,
            limit: MAX_PIXELS,
            bytes: Some(pixels as f64 * 4.0),
        });
    }
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| Error::Output("rendering the picture: empty size".into()))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| Error::Output(format!("encoding the PNG: {e}")))
}

/// Trails of agents (XY), one polyline each, and their last positions.
pub fn trails(title: &str, trails: &[Vec<(f64, f64)>]) -> String {
    let f = Frame::new(trails.iter().flatten().copied(), 0.0, true);
    let mut body = String::new();
    f.axes(&mut body, title, "x", "y");
    for (i, tr) in trails.iter().enumerate() {
        let hue = (i * 137) % 360;
        f.polyline(
            &mut body,
            tr,
            &format!(r#"stroke="hsl({hue},60%,50%)" stroke-width="1" opacity="0.7""#),
        );
        if let Some(&(x, y)) = tr.last() {
            let _ = writeln!(
                body,
                r#"<circle class="agent" cx="{:.2}" cy="{:.2}" r="2.5" fill="hsl({hue},60%,40%)"/>"#,
                f.px(x),
                f.py(y)
            );
        }
    }
    document(1, &body)
}
