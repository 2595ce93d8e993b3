//! SVG pictures of keyframe channels and crowd trails.

use inbetween::arclen::{ArcTable, Path as _};
use inbetween::{Error, Result, Track, json};
use std::fmt::Write as _;
use std::path::Path;

use std::path::PathBuf;

/// Arguments of `inbetween plot`.
#[derive(clap::Args, Debug)]
pub(super) struct PlotArgs {
    /// JSON keyframe file.
    pub(super) file: PathBuf,
    /// Output file: SVG, or PNG when it ends in .png.
    #[arg(short, long)]
    pub(super) output: PathBuf,
    /// A channel to draw (repeatable; default: all, at most 8).
    #[arg(long)]
    pub(super) channel: Vec<String>,
}

const W: f64 = 820.0;
/// Height of a value or path panel.
const H: f64 = 420.0;
/// Height of a speed panel.
const HS: f64 = 240.0;
/// Left margin (tick labels), top margin (title and legend), other margins.
const LEFT: f64 = 64.0;
const TOP: f64 = 58.0;
const PAD: f64 = 40.0;
const DOTS: usize = 24;

/// Round-number ticks over `[lo, hi]`: steps of 1, 2 or 5 × 10^k, about
/// `target` of them, every tick inside the range.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![];
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&st| st >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| k as f64 * step)
        // -0 and rounding noise written as the round number it stands for
        .map(|x| if x.abs() < step * 1e-9 { 0.0 } else { x })
        .collect()
}

/// A tick label: the round number `x` of a tick `step` apart written with
/// the digits the step needs; in scientific notation where it is tiny or
/// huge (ticks 1e-7 apart were all "0", times near 1e30 ran to 37 digits).
fn label(x: f64, step: f64) -> String {
    if x == 0.0 || !x.is_finite() || step.is_nan() || step <= 0.0 {
        return if x == 0.0 { "0".into() } else { format!("{x}") };
    }
    let step_exp = step.log10().floor() as i32;
    let trim = |m: &str| -> String {
        if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            m.to_string()
        }
    };
    if (1e-4..1e6).contains(&x.abs()) && step_exp >= -4 {
        let decimals = (-step_exp).max(0) as usize;
        let s = trim(&format!("{x:.decimals$}"));
        return if s == "-0" { "0".into() } else { s };
    }
    let digits = (x.abs().log10().floor() as i32 - step_exp).max(0) as usize;
    let s = format!("{x:.digits$e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim(m)),
        None => s,
    }
}

/// Maps data bounds to a panel.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    top: f64,
    h: f64,
}

impl Frame {
    fn new(points: impl Iterator<Item = (f64, f64)>, top: f64, h: f64, equal: bool) -> Self {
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
        // a flat or empty extent (or a NaN) gets a unit box, wider far from
        // 0 (at 1e16 a unit is below the spacing of f64s there)
        let flat = |a: f64, b: f64| -> (f64, f64) {
            if b.partial_cmp(&a) == Some(std::cmp::Ordering::Greater) {
                return (a, b);
            }
            let a = if a.is_finite() { a } else { 0.0 };
            let w = 1f64.max(a.abs() * 1e-9);
            (a - w, a + w)
        };
        (x0, x1) = flat(x0, x1);
        (y0, y1) = flat(y0, y1);
        let (mx, my) = (0.04 * (x1 - x0), 0.04 * (y1 - y0));
        (x0, x1, y0, y1) = (x0 - mx, x1 + mx, y0 - my, y1 + my);
        if equal {
            // same scale on both axes, so paths keep their shape
            let sx = (x1 - x0) / (W - LEFT - PAD);
            let sy = (y1 - y0) / (h - TOP - PAD);
            let s = sx.max(sy);
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            let (hx, hy) = (s * (W - LEFT - PAD) / 2.0, s * (h - TOP - PAD) / 2.0);
            (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
        }
        Self {
            x0,
            x1,
            y0,
            y1,
            top,
            h,
        }
    }
    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x0) / (self.x1 - self.x0) * (W - LEFT - PAD)
    }
    fn py(&self, y: f64) -> f64 {
        self.top + self.h - PAD - (y - self.y0) / (self.y1 - self.y0) * (self.h - TOP - PAD)
    }
    /// The panel's box, title, grid lines at round-number ticks with their
    /// labels on both axes, and the axis labels (with units).
    fn axes(&self, s: &mut String, title: &str, xlabel: &str, ylabel: &str) {
        let (l, r, t, b) = (LEFT, W - PAD, self.top + TOP, self.top + self.h - PAD);
        let _ = writeln!(
            s,
            r##"<rect x="{l}" y="{t}" width="{}" height="{}" fill="#fbfbfd" stroke="#c8c8d0"/>"##,
            r - l,
            b - t
        );
        let xs = nice_ticks(self.x0, self.x1, 8);
        let step = |t: &[f64]| if t.len() > 1 { t[1] - t[0] } else { 1.0 };
        let (sx, ys) = (step(&xs), nice_ticks(self.y0, self.y1, 6));
        let sy = step(&ys);
        for x in xs {
            let px = self.px(x);
            let _ = writeln!(
                s,
                r##"<line class="grid-x" x1="{px:.2}" y1="{t}" x2="{px:.2}" y2="{b}" stroke="#e2e2ea"/><text class="tick-x" x="{px:.2}" y="{}" font-size="10" fill="#555" text-anchor="middle">{}</text>"##,
                b + 13.0,
                label(x, sx)
            );
        }
        for y in ys {
            let py = self.py(y);
            let _ = writeln!(
                s,
                r##"<line class="grid-y" x1="{l}" y1="{py:.2}" x2="{r}" y2="{py:.2}" stroke="#e2e2ea"/><text class="tick-y" x="{}" y="{:.2}" font-size="10" fill="#555" text-anchor="end">{}</text>"##,
                l - 5.0,
                py + 3.5,
                label(y, sy)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{l}" y="{}" font-size="15" font-weight="bold">{}</text>"#,
            self.top + 24.0,
            esc(title)
        );
        let _ = writeln!(
            s,
            r##"<text class="axis-label" x="{}" y="{}" font-size="11" fill="#333" text-anchor="middle">{}</text>"##,
            (l + r) / 2.0,
            b + 30.0,
            esc(xlabel)
        );
        let _ = writeln!(
            s,
            r##"<text class="axis-label" x="14" y="{}" font-size="11" fill="#333" transform="rotate(-90 14 {})" text-anchor="middle">{}</text>"##,
            (t + b) / 2.0,
            (t + b) / 2.0,
            esc(ylabel)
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
    /// A legend in a row between the title and the panel, right-aligned:
    /// (SVG of a 20 × 10 marker drawn at the origin, text) per entry.
    fn legend(&self, s: &mut String, entries: &[(&str, &str)]) {
        // (text width estimated at 6.2 px a character of 11 px type)
        let widths: Vec<f64> = entries
            .iter()
            .map(|(_, t)| 26.0 + 6.2 * t.chars().count() as f64 + 14.0)
            .collect();
        let mut x = W - PAD - widths.iter().sum::<f64>();
        let y = self.top + 36.0;
        s.push_str("<g class=\"legend\" font-size=\"11\">\n");
        for ((marker, text), w) in entries.iter().zip(&widths) {
            let _ = writeln!(
                s,
                r#"<g class="legend-entry" transform="translate({x:.1} {y})">{marker}<text x="26" y="9">{}</text></g>"#,
                esc(text)
            );
            x += w;
        }
        s.push_str("</g>\n");
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const CURVE: &str = r##"stroke="#2b6cb0" stroke-width="2""##;
const LEG_CURVE: &str =
    r##"<line x1="0" y1="5" x2="20" y2="5" stroke="#2b6cb0" stroke-width="2"/>"##;
const LEG_KEY: &str = r##"<circle cx="10" cy="5" r="5" fill="#e53e3e" stroke="white"/>"##;

fn value_panel(s: &mut String, t: &Track, top: f64) {
    let (a, b) = t.range();
    let span = (b - a).max(1e-9);
    let (lo, hi) = (a - 0.05 * span, b + 0.05 * span);
    let curve: Vec<(f64, f64)> = (0..=400)
        .map(|i| lo + (hi - lo) * i as f64 / 400.0)
        .map(|x| (x, t.eval(x).x))
        .collect();
    let f = Frame::new(curve.iter().copied(), top, H, false);
    f.axes(
        s,
        &format!(
            "{} ({}, {})",
            t.name(),
            t.interpolation().name(),
            t.extrapolation().name()
        ),
        "time t (s)",
        "value",
    );
    f.polyline(s, &curve, CURVE);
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
    f.legend(s, &[(LEG_CURVE, "the channel"), (LEG_KEY, "key")]);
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
    let f = Frame::new(all, top, H, true);
    f.axes(
        s,
        &format!("{} ({}), XY projection", t.name(), t.interpolation().name()),
        "x",
        "y",
    );
    f.polyline(s, &curve, CURVE);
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
    let table = ArcTable::arcs(t, 1024);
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
    f.legend(
        s,
        &[
            (LEG_CURVE, "the path"),
            (LEG_KEY, "key"),
            (
                r##"<line x1="0" y1="5" x2="20" y2="5" stroke="#999" stroke-dasharray="4 3"/>"##,
                "tangent handle",
            ),
            (
                r##"<circle cx="10" cy="5" r="3.5" fill="#3182ce"/>"##,
                "equal time steps",
            ),
            (
                r##"<circle cx="10" cy="5" r="5" fill="none" stroke="#dd6b20" stroke-width="2"/>"##,
                "equal arc length",
            ),
        ],
    );
}

/// Speed over time under a path: `|p'(t)|` as keyed, and the speed of
/// the same path traversed in the same time at constant speed (`L / T`)
/// and eased in and out (`L/T · σ'(τ)`, the lecture's sine ease).
fn speed_panel(s: &mut String, t: &Track, top: f64) {
    let (a, b) = t.range();
    let dur = (b - a).max(1e-300);
    let n = 400;
    let keyed: Vec<(f64, f64)> = (0..=n)
        .map(|i| a + (b - a) * i as f64 / n as f64)
        .map(|x| (x, t.velocity(x).length()))
        .collect();
    let length = inbetween::arclen::length(t, 1e-9);
    let constant = length / dur;
    let ease = inbetween::velocity::Profile::EaseInOutSine;
    let eased: Vec<(f64, f64)> = (0..=n)
        .map(|i| i as f64 / n as f64)
        .map(|u| (a + (b - a) * u, constant * ease.sigma_dot(u)))
        .collect();
    let f = Frame::new(
        keyed
            .iter()
            .chain(&eased)
            .copied()
            .chain([(a, 0.0), (a, constant)]),
        top,
        HS,
        false,
    );
    f.axes(
        s,
        &format!("{}: speed over time", t.name()),
        "time t (s)",
        "speed (units/s)",
    );
    f.polyline(s, &keyed, &format!(r#"class="speed-keyed" {CURVE}"#));
    f.polyline(
        s,
        &[(a, constant), (b, constant)],
        r##"class="speed-constant" stroke="#dd6b20" stroke-width="2" stroke-dasharray="6 4""##,
    );
    f.polyline(
        s,
        &eased,
        r##"class="speed-eased" stroke="#38a169" stroke-width="2""##,
    );
    f.legend(
        s,
        &[
            (LEG_CURVE, "|p'(t)| as keyed"),
            (
                r##"<line x1="0" y1="5" x2="20" y2="5" stroke="#dd6b20" stroke-width="2" stroke-dasharray="6 4"/>"##,
                "constant speed (sample)",
            ),
            (
                r##"<line x1="0" y1="5" x2="20" y2="5" stroke="#38a169" stroke-width="2"/>"##,
                "ease-sine (sample)",
            ),
        ],
    );
}

/// An SVG document `height` high.
fn document(height: f64, body: &str) -> String {
    let h = height.max(H);
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{h}\" viewBox=\"0 0 {W} {h}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{body}</svg>\n"
    )
}

/// The picture of one or all channels of a file: a value panel per
/// 1-component channel, a path panel and a speed panel per path.
pub fn svg(tracks: &[&Track]) -> String {
    let mut body = String::new();
    let mut top = 0.0;
    for t in tracks {
        if t.dim() == 1 {
            value_panel(&mut body, t, top);
            top += H;
        } else {
            path_panel(&mut body, t, top);
            speed_panel(&mut body, t, top + H);
            top += H + HS;
        }
    }
    document(top, &body)
}

/// The most channels one picture draws when none are named: a file with
/// more gets the first ones drawn and a notice of how to pick others.
pub const MAX_DRAWN: usize = 8;
/// The most channels `--channel` may name (each is a panel of its own).
pub const MAX_CHANNELS: usize = 64;
/// The most pixels of a PNG (400 MB of pixmap).
pub const MAX_PIXELS: u64 = 100_000_000;

/// `inbetween plot`: the named channels (all when none is named, at most
/// [`MAX_DRAWN`] of them).
pub fn run(file: &Path, out: &Path, channels: &[String]) -> Result<()> {
    let doc = json::load(file)?;
    let rotations: Vec<&str> = doc.rotations.iter().map(|r| r.name()).collect();
    let mut tracks: Vec<&Track> = vec![];
    for c in channels {
        if rotations.contains(&c.as_str()) {
            return Err(Error::Usage(format!(
                "{}: '{c}' is a rotation; plot draws value channels",
                file.display()
            )));
        }
        tracks.push(
            doc.clip
                .channel(c)
                .ok_or_else(|| Error::Usage(format!("{}: no channel '{c}'", file.display())))?,
        );
    }
    if channels.is_empty() {
        if !rotations.is_empty() {
            super::progress::notice(format_args!(
                "rotation channels {rotations:?} are not drawn (plot draws value channels)"
            ));
        }
        tracks = doc.clip.channels().collect();
        if tracks.len() > MAX_DRAWN {
            super::progress::notice(format_args!(
                "{}: {} channels; drawing the first {MAX_DRAWN} ({}); name the ones to draw with --channel NAME (repeatable)",
                file.display(),
                tracks.len(),
                tracks[..MAX_DRAWN]
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            tracks.truncate(MAX_DRAWN);
        }
    }
    if tracks.is_empty() {
        return Err(Error::Usage(format!(
            "{}: the file has no channels",
            file.display()
        )));
    }
    if tracks.len() > MAX_CHANNELS {
        return Err(Error::TooLarge {
            what: "--channel (channels to plot)".into(),
            count: tracks.len() as f64,
            limit: MAX_CHANNELS as u64,
            bytes: None,
        });
    }
    emit_picture(out, &svg(&tracks))
}

/// Writes the SVG document `picture` to `out`: as PNG when the name ends
/// in .png, else as it is.
pub fn emit_picture(out: &Path, picture: &str) -> Result<()> {
    if out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        super::output::emit_bytes(Some(out), &png(picture)?)
    } else {
        super::output::emit(Some(out), picture)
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
    let f = Frame::new(trails.iter().flatten().copied(), 0.0, H, true);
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
    document(H, &body)
}

/// Whether `p` names a picture (.svg or .png).
pub(super) fn is_picture(p: &std::path::Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg") || e.eq_ignore_ascii_case("png"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers_inside_the_range() {
        for (lo, hi) in [
            (0.0, 1.0),
            (-1.76, 7.89),
            (1e-7, 3.3e-7),
            (-1234.5, -1200.0),
            (0.0, 4.0),
            (99.0, 101.0),
            (1e30, 3.3e30),
            (-2e-9, 7e-9),
            (1234567.0, 1234599.0),
        ] {
            let t = nice_ticks(lo, hi, 6);
            assert!((3..=15).contains(&t.len()), "{lo} {hi}: {t:?}");
            assert!(t.iter().all(|&x| x >= lo && x <= hi), "{lo} {hi}: {t:?}");
            let step = t[1] - t[0];
            let mag = 10f64.powf(step.log10().floor());
            let m = step / mag;
            assert!(
                [1.0, 2.0, 5.0].iter().any(|r| (m - r).abs() < 1e-9),
                "{lo} {hi}: step {step}"
            );
            for w in t.windows(2) {
                assert!(((w[1] - w[0]) - step).abs() < 1e-9 * step);
            }
            // every tick a whole multiple of the step, written short, and
            // told apart from its neighbours
            for &x in &t {
                assert!(((x / step) - (x / step).round()).abs() < 1e-6);
                assert!(label(x, step).len() <= 12, "{}", label(x, step));
            }
            let labels: Vec<String> = t.iter().map(|&x| label(x, step)).collect();
            for (w, x) in labels.windows(2).zip(&t) {
                assert_ne!(w[0], w[1], "{lo} {hi}: {labels:?}");
                // each label reads back as its tick
                let back: f64 = w[0].parse().unwrap();
                assert!((back - x).abs() <= 1e-6 * step, "{} for {x}", w[0]);
            }
        }
        assert!(nice_ticks(1.0, 1.0, 6).is_empty());
        assert!(nice_ticks(f64::NAN, 1.0, 6).is_empty());
        assert_eq!(label(-0.0, 1.0), "0");
        assert_eq!(label(0.5, 0.5), "0.5");
        assert_eq!(label(2.0, 1.0), "2");
        assert_eq!(label(3e-7, 1e-7), "3e-7");
        assert_eq!(label(2.5e30, 5e29), "2.5e30");
    }
}
