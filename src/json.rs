//! The JSON keyframe format.
//!
//! ```json
//! {
//!   "channels": {
//!     "position":  { "interpolation": "catmull-rom", "extrapolation": "clamp",
//!                    "keys": [ {"t": 0.0, "v": [0, 0, 0]}, {"t": 1.5, "v": [4, 2, 0]} ] },
//!     "roughness": { "interpolation": "linear", "keys": [ {"t": 0.0, "v": 0.2}, {"t": 2.0, "v": 0.8} ] }
//!   },
//!   "rotations": { "head": { "interpolation": "squad",
//!                  "keys": [ {"t": 0.0, "q": [0, 0, 0, 1]}, {"t": 1.0, "q": [0, 0.7071068, 0, 0.7071068]} ] } },
//!   "curves": { "arc": { "bezier": [[0, 0], [1, 2], [3, 2], [4, 0]] } }
//! }
//! ```
//!
//! Every error, from malformed JSON to an unsorted key, is an
//! [`Error::File`] with the file, line and column (of the offending key or
//! channel for validation errors) and the channel and key index.

use crate::clip::Clip;
use crate::error::{Error, Result};
use crate::interp::Interpolation;
use crate::interp::bezier_curve::BezierCurve;
use crate::keys::Key;
use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
use crate::track::{Extrapolation, Track};
use crate::value::from_components;
use serde::Deserialize;
use serde::de::{MapAccess, Visitor};
use serde_json::value::RawValue;
use std::fmt;

/// A loaded document: the channels as a clip, the rotation channels, and
/// the any-degree curves.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Document {
    /// Every channel, validated and compiled.
    pub clip: Clip,
    /// Every rotation channel, in file order (names distinct from the
    /// channels').
    pub rotations: Vec<RotationTrack>,
    /// Every curve, in file order.
    pub curves: Vec<BezierCurve>,
    /// Where each channel and rotation channel and its keys sit in the
    /// file, for [`Document::locate`].
    places: Places,
}

/// Line and column (1-based) of a channel, and of each of its keys.
pub(crate) type Place = ((usize, usize), Vec<(usize, usize)>);

/// The file name, and per channel name the byte-offset line and column of
/// the channel and of each of its keys.
#[derive(Debug, Clone, Default, PartialEq)]
struct Places {
    file: String,
    channels: std::collections::HashMap<String, Place>,
}

impl Document {
    /// `e` placed in the file: an error that names a channel (and key) of
    /// this document becomes an [`Error::File`] at that key's (or the
    /// channel's) line and column, with `e` as its `inner`; other errors
    /// come back unchanged.
    pub fn locate(&self, e: Error) -> Error {
        let Some(at) = e.at() else { return e };
        let Some((base, keys)) = self.places.channels.get(&at.channel) else {
            return e;
        };
        let (line, column) = at.key.and_then(|k| keys.get(k).copied()).unwrap_or(*base);
        Error::File {
            file: self.places.file.clone(),
            line,
            column,
            message: e.to_string(),
            inner: Some(Box::new(e)),
        }
    }

    /// Checks that every channel and rotation holds in f32, as the GPU and
    /// the f32 paths carry it: the keys, tangents and Bezier handles of the
    /// piecewise channels, the key values of the global ones (what
    /// [`crate::bake::Baker::new`] packs). Errors: [`Error::File`] at the
    /// key whose number overflows f32 (|x| > 3.4e38), naming channel and key.
    pub fn check_f32(&self) -> Result<()> {
        use crate::bake::{BakeChannel, Baker, Device};
        let mut channels: Vec<BakeChannel> = self.clip.channels().map(BakeChannel::track).collect();
        channels.extend(self.rotations.iter().map(BakeChannel::rotation));
        Baker::new(channels, Device::Cpu)
            .map(|_| ())
            .map_err(|e| self.locate(e))
    }
}

/// A JSON object kept as (name, raw value) pairs in file order, so that
/// duplicate names are caught and positions are known.
pub(crate) struct Entries<'a>(pub(crate) Vec<(String, &'a RawValue)>);

impl<'de: 'a, 'a> Deserialize<'de> for Entries<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V<'a>(std::marker::PhantomData<&'a ()>);
        impl<'de: 'a, 'a> Visitor<'de> for V<'a> {
            type Value = Entries<'a>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<M: MapAccess<'de>>(
                self,
                mut m: M,
            ) -> std::result::Result<Entries<'a>, M::Error> {
                let mut v: Vec<(String, &'a RawValue)> = vec![];
                let mut seen = std::collections::HashSet::new();
                while let Some((k, raw)) = m.next_entry::<String, &'a RawValue>()? {
                    if !seen.insert(k.clone()) {
                        return Err(serde::de::Error::custom(format!("duplicate name '{k}'")));
                    }
                    v.push((k, raw));
                }
                Ok(Entries(v))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DocDef<'a> {
    #[serde(borrow, default)]
    channels: Option<Entries<'a>>,
    #[serde(borrow, default)]
    rotations: Option<Entries<'a>>,
    #[serde(borrow, default)]
    curves: Option<Entries<'a>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChannelDef<'a> {
    interpolation: String,
    #[serde(default)]
    extrapolation: Option<String>,
    #[serde(default)]
    tension: Option<f64>,
    #[serde(borrow)]
    keys: Vec<&'a RawValue>,
}

enum ValueDef {
    Scalar(f64),
    Vector(Vec<f64>),
}

impl<'de> Deserialize<'de> for ValueDef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ValueDef;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of 1 to 4 numbers")
            }
            fn visit_f64<E: serde::de::Error>(self, x: f64) -> std::result::Result<ValueDef, E> {
                Ok(ValueDef::Scalar(x))
            }
            fn visit_i64<E: serde::de::Error>(self, x: i64) -> std::result::Result<ValueDef, E> {
                Ok(ValueDef::Scalar(x as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, x: u64) -> std::result::Result<ValueDef, E> {
                Ok(ValueDef::Scalar(x as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> std::result::Result<ValueDef, A::Error> {
                let mut v = vec![];
                while let Some(x) = a.next_element::<f64>()? {
                    if v.len() == 4 {
                        return Err(serde::de::Error::custom(
                            "more than 4 components; 1 to 4 are supported",
                        ));
                    }
                    v.push(x);
                }
                Ok(ValueDef::Vector(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl ValueDef {
    fn components(&self) -> &[f64] {
        match self {
            Self::Scalar(x) => std::slice::from_ref(x),
            Self::Vector(v) => v,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyDef {
    t: f64,
    v: ValueDef,
    #[serde(rename = "in", default)]
    tin: Option<ValueDef>,
    #[serde(default)]
    out: Option<ValueDef>,
    #[serde(default)]
    tension: Option<f64>,
    #[serde(default)]
    continuity: Option<f64>,
    #[serde(default)]
    bias: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotationDef<'a> {
    interpolation: String,
    #[serde(default)]
    extrapolation: Option<String>,
    #[serde(default)]
    normalize: bool,
    #[serde(borrow)]
    keys: Vec<&'a RawValue>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotationKeyDef {
    t: f64,
    q: [f64; 4],
    #[serde(rename = "in", default)]
    tin: Option<[f64; 4]>,
    #[serde(default)]
    out: Option<[f64; 4]>,
    #[serde(default)]
    tension: Option<f64>,
    #[serde(default)]
    continuity: Option<f64>,
    #[serde(default)]
    bias: Option<f64>,
}

/// Parses a rotation interpolation name.
pub fn rotation_from_name(name: &str) -> Option<RotationInterpolation> {
    use RotationInterpolation as R;
    Some(match name {
        "step" => R::Step,
        "slerp" => R::Slerp,
        "nlerp" => R::Nlerp,
        "squad" => R::Squad,
        "kochanek-bartels" => R::KochanekBartels,
        "cubic-spline" => R::CubicSpline,
        _ => return None,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CurveDef {
    bezier: Vec<ValueDef>,
}

/// Line and column (1-based) of byte `offset` in `src`.
fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, col)
}

/// Byte offset of `raw` inside `src` (it borrows from it).
pub(crate) fn offset_of(src: &str, raw: &RawValue) -> usize {
    (raw.get().as_ptr() as usize).saturating_sub(src.as_ptr() as usize)
}

/// Parses the interpolation name; `tension` is the channel's (cardinal).
pub fn interpolation_from_name(name: &str, tension: Option<f64>) -> Option<Interpolation> {
    Some(match name {
        "step" => Interpolation::Step,
        "linear" => Interpolation::Linear,
        "hermite" => Interpolation::Hermite,
        "catmull-rom" => Interpolation::CatmullRom,
        "cardinal" => Interpolation::Cardinal {
            tension: tension.unwrap_or(0.0),
        },
        "kochanek-bartels" => Interpolation::KochanekBartels,
        "bezier" => Interpolation::Bezier,
        "polynomial" => Interpolation::Polynomial,
        "lagrange" => Interpolation::Lagrange,
        "barycentric" => Interpolation::Barycentric,
        _ => return None,
    })
}

/// Parses the extrapolation name.
pub fn extrapolation_from_name(name: &str) -> Option<Extrapolation> {
    Some(match name {
        "clamp" => Extrapolation::Clamp,
        "linear" => Extrapolation::Linear,
        "cycle" => Extrapolation::Cycle,
        "ping-pong" => Extrapolation::PingPong,
        _ => return None,
    })
}

pub(crate) struct Ctx<'s> {
    file: &'s str,
    src: &'s str,
    /// (line, byte offset of that line's start, byte offset) of the last
    /// position looked up by [`Ctx::places`].
    cursor: std::cell::Cell<(usize, usize, usize)>,
}

impl<'s> Ctx<'s> {
    /// The context of `src` (without a byte-order mark: [`without_bom`]),
    /// `file` naming it in errors.
    pub(crate) fn new(file: &'s str, src: &'s str) -> Self {
        Ctx {
            file,
            src,
            cursor: std::cell::Cell::new((1, 0, 0)),
        }
    }

    /// The file's name, as errors give it.
    pub(crate) fn file(&self) -> &str {
        self.file
    }

    pub(crate) fn at(&self, offset: usize, message: String, inner: Option<Error>) -> Error {
        let (line, column) = line_col(self.src, offset);
        Error::File {
            file: self.file.to_owned(),
            line,
            column,
            message,
            inner: inner.map(Box::new),
        }
    }

    /// A track's validation error, placed at the key it names (the byte
    /// offsets of the keys are `key_pos`), else at the channel (`base`).
    fn track(&self, e: Error, key_pos: &[usize], base: usize) -> Error {
        let pos = e
            .at()
            .and_then(|a| a.key)
            .and_then(|k| key_pos.get(k).copied())
            .unwrap_or(base);
        self.at(pos, e.to_string(), Some(e))
    }

    /// Line and column of the channel at `base` and of its keys. Channels
    /// and keys come in file order, so one cursor walks the text once for
    /// the whole file (it restarts only if asked for an earlier offset).
    fn places(&self, base: usize, key_pos: &[usize]) -> Place {
        let bytes = self.src.as_bytes();
        let seek = |to: usize| {
            let to = to.min(bytes.len());
            let (mut line, mut col_start, mut at) = self.cursor.get();
            if to < at {
                (line, col_start, at) = (1, 0, 0);
            }
            for (i, &c) in bytes[at..to].iter().enumerate() {
                if c == b'\n' {
                    line += 1;
                    col_start = at + i + 1;
                }
            }
            self.cursor.set((line, col_start, to));
            (line, to - col_start + 1)
        };
        let b = seek(base);
        (b, key_pos.iter().map(|&k| seek(k)).collect())
    }

    /// Each raw key of a channel parsed as `T`, and the byte offsets of
    /// the keys; `what` names the channel in errors (`channel 'x'`).
    fn keys<T: serde::de::DeserializeOwned>(
        &self,
        raws: &[&RawValue],
        what: &str,
    ) -> Result<(Vec<T>, Vec<usize>)> {
        let mut defs = Vec::with_capacity(raws.len());
        let mut pos = Vec::with_capacity(raws.len());
        for (i, raw) in raws.iter().enumerate() {
            let base = offset_of(self.src, raw);
            pos.push(base);
            defs.push(
                serde_json::from_str(raw.get())
                    .map_err(|e| self.serde(base, e, &format!("{what}, key {i}")))?,
            );
        }
        Ok((defs, pos))
    }

    /// A serde error inside the raw value starting at `base`.
    pub(crate) fn serde(&self, base: usize, e: serde_json::Error, what: &str) -> Error {
        let (l, c) = (e.line(), e.column());
        let (bl, bc) = line_col(self.src, base);
        let (line, column) = if l <= 1 {
            (bl, bc + c.saturating_sub(1))
        } else {
            (bl + l - 1, c)
        };
        let msg = e.to_string();
        let msg = msg.split(" at line ").next().unwrap_or(&msg).to_owned();
        Error::File {
            file: self.file.to_owned(),
            line,
            column,
            message: format!("{what}: {msg}"),
            inner: None,
        }
    }
}

/// `src` with a UTF-8 byte-order mark (which JSON parsers may ignore)
/// replaced by three spaces, keeping every byte offset.
pub(crate) fn without_bom(src: &str) -> std::borrow::Cow<'_, str> {
    match src.strip_prefix('\u{feff}') {
        Some(rest) => format!("   {rest}").into(),
        None => src.into(),
    }
}

/// One channel of the keyframe format (`{"interpolation": …, "keys": […]}`)
/// named `name` at `raw` in the text of `cx`, validated, with where it
/// and its keys sit. Errors: [`Error::File`] at the channel or key.
pub(crate) fn channel(cx: &Ctx, name: &str, raw: &RawValue) -> Result<(Track, Place)> {
    let src = cx.src;
    let base = offset_of(src, raw);
    let ch: ChannelDef = serde_json::from_str(raw.get())
        .map_err(|e| cx.serde(base, e, &format!("channel '{name}'")))?;
    let interp = interpolation_from_name(&ch.interpolation, ch.tension).ok_or_else(|| {
        cx.at(
            base,
            format!(
                "channel '{name}': unknown interpolation '{}' (step, linear, hermite, catmull-rom, cardinal, kochanek-bartels, bezier, polynomial, lagrange, barycentric)",
                ch.interpolation
            ),
            None,
        )
    })?;
    let extrap = match &ch.extrapolation {
        None => Extrapolation::Clamp,
        Some(e) => extrapolation_from_name(e).ok_or_else(|| {
            cx.at(base, format!("channel '{name}': unknown extrapolation '{e}' (clamp, linear, cycle, ping-pong)"), None)
        })?,
    };
    let (defs, key_pos) = cx.keys::<KeyDef>(&ch.keys, &format!("channel '{name}'"))?;
    let mut keys = Vec::with_capacity(defs.len());
    for (i, (kd, &kbase)) in defs.iter().zip(&key_pos).enumerate() {
        let value = |v: &ValueDef, what: &str| {
            from_components(v.components()).map(|x| (x, v.components().len())).ok_or_else(|| {
                cx.at(
                    kbase,
                    format!("channel '{name}', key {i}: {what} has {} components; 1 to 4 are supported", v.components().len()),
                    None,
                )
            })
        };
        let (v, dim) = value(&kd.v, "v")?;
        let mut k = Key::from_dvec4(kd.t, v, dim);
        if let Some(x) = &kd.tin {
            k.tin = Some(value(x, "in")?);
        }
        if let Some(x) = &kd.out {
            k.tout = Some(value(x, "out")?);
        }
        k.tcb.tension = kd.tension.unwrap_or(0.0);
        k.tcb.continuity = kd.continuity.unwrap_or(0.0);
        k.tcb.bias = kd.bias.unwrap_or(0.0);
        keys.push(k);
    }
    let track = Track::new(name, keys, interp).map_err(|e| cx.track(e, &key_pos, base))?;
    Ok((track.with_extrapolation(extrap), cx.places(base, &key_pos)))
}

/// Loads a document from JSON text; `file` names it in errors.
///
/// Errors: [`Error::File`] for everything: malformed JSON, unknown fields,
/// wrong types, unknown interpolation or extrapolation names, values of 0
/// or more than 4 components, and every validation error of
/// [`Track::new`] (then `inner` holds it, naming the channel and key).
pub fn parse(file: &str, src: &str) -> Result<Document> {
    let src = without_bom(src);
    let cx = Ctx::new(file, &src);
    let src: &str = &src;
    let doc: DocDef = serde_json::from_str(src).map_err(|e| cx.serde(0, e, "document"))?;
    let mut out = Document::default();
    out.places.file = file.to_owned();
    for (name, raw) in doc.channels.map(|e| e.0).unwrap_or_default() {
        let base = offset_of(src, raw);
        let (track, place) = channel(&cx, &name, raw)?;
        out.places.channels.insert(name.clone(), place);
        out.clip
            .insert(track)
            .map_err(|e| cx.at(base, e.to_string(), Some(e)))?;
    }
    for (name, raw) in doc.rotations.map(|e| e.0).unwrap_or_default() {
        let base = offset_of(src, raw);
        let rd: RotationDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("rotation '{name}'")))?;
        if out.clip.channel(&name).is_some() {
            return Err(cx.at(
                base,
                format!("rotation '{name}': a channel has that name"),
                None,
            ));
        }
        let interp = rotation_from_name(&rd.interpolation).ok_or_else(|| {
            cx.at(
                base,
                format!(
                    "rotation '{name}': unknown interpolation '{}' (step, slerp, nlerp, squad, kochanek-bartels, cubic-spline)",
                    rd.interpolation
                ),
                None,
            )
        })?;
        let extrap = match &rd.extrapolation {
            None => Extrapolation::Clamp,
            Some(e) => extrapolation_from_name(e).ok_or_else(|| {
                cx.at(
                    base,
                    format!(
                        "rotation '{name}': unknown extrapolation '{e}' (clamp, cycle, ping-pong)"
                    ),
                    None,
                )
            })?,
        };
        let (defs, key_pos) = cx.keys::<RotationKeyDef>(&rd.keys, &format!("rotation '{name}'"))?;
        let mut keys = Vec::with_capacity(defs.len());
        for kd in &defs {
            let mut k = RotationKey::new(kd.t, glam::DQuat::from_array(kd.q)).with_tcb(
                kd.tension.unwrap_or(0.0),
                kd.continuity.unwrap_or(0.0),
                kd.bias.unwrap_or(0.0),
            );
            if kd.tin.is_some() || kd.out.is_some() {
                let z = [0.0; 4];
                k = k.with_tangents(
                    glam::DVec4::from_array(kd.tin.unwrap_or(z)),
                    glam::DVec4::from_array(kd.out.unwrap_or(z)),
                );
            }
            keys.push(k);
        }
        let built = if rd.normalize {
            RotationTrack::normalized(&name, keys, interp)
        } else {
            RotationTrack::new(&name, keys, interp)
        };
        let track = built
            .and_then(|t| t.with_extrapolation(extrap))
            .map_err(|e| cx.track(e, &key_pos, base))?;
        out.places
            .channels
            .insert(name.clone(), cx.places(base, &key_pos));
        out.rotations.push(track);
    }
    for (name, raw) in doc.curves.map(|e| e.0).unwrap_or_default() {
        let base = offset_of(src, raw);
        let cd: CurveDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("curve '{name}'")))?;
        let dim = cd.bezier.first().map_or(0, |p| p.components().len());
        let mut pts = vec![];
        for (i, p) in cd.bezier.iter().enumerate() {
            let c = p.components();
            if c.len() != dim {
                return Err(cx.at(
                    base,
                    format!(
                        "curve '{name}': point {i} has {} components, point 0 has {dim}",
                        c.len()
                    ),
                    None,
                ));
            }
            pts.push(from_components(c).ok_or_else(|| {
                cx.at(
                    base,
                    format!("curve '{name}': points have {dim} components; 1 to 4 are supported"),
                    None,
                )
            })?);
        }
        let c = BezierCurve::from_dvec4(&name, pts, dim.max(1))
            .map_err(|e| cx.at(base, e.to_string(), Some(e)))?;
        out.curves.push(c);
    }
    Ok(out)
}

/// Reads and parses a file. Errors: [`Error::Io`] when it cannot be read,
/// else those of [`parse`].
pub fn load(path: &std::path::Path) -> Result<Document> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_bytes(&name, &bytes)
}

/// [`parse`] for bytes: text that is not UTF-8 is an [`Error::File`] at the
/// line and column of the first bad byte.
pub fn parse_bytes(file: &str, bytes: &[u8]) -> Result<Document> {
    match std::str::from_utf8(bytes) {
        Ok(src) => parse(file, src),
        Err(e) => {
            let good = e.valid_up_to();
            // the prefix is valid UTF-8 by construction
            let src = std::str::from_utf8(&bytes[..good]).unwrap_or_default();
            let (line, column) = line_col(src, good);
            Err(Error::File {
                file: file.to_owned(),
                line,
                column,
                message: format!(
                    "byte 0x{:02x} is not UTF-8 (the file must be UTF-8 text)",
                    bytes[good]
                ),
                inner: None,
            })
        }
    }
}
