//! Helpers shared by the integration tests: fixed-seed random keys and tracks.
#![allow(dead_code)]

use glam::DVec4;
use inbetween::{Interpolation, Key, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub mod hard;
pub mod rig;
pub mod truth;

/// The `inbetween` command, built by cargo for the tests.
pub fn bin() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("inbetween").unwrap()
}

/// Runs the command with `args` under the shell limit `ulimit` (such as
/// `-v 1048576` or `-f 30`); its exit code (`None`: ended by a signal) and
/// stderr. Arguments are quoted for the shell.
#[cfg(unix)]
#[allow(dead_code)]
pub fn run_limited(ulimit: &str, args: &[&str]) -> (Option<i32>, String) {
    let quoted: Vec<String> = args
        .iter()
        .map(|a| format!("'{}'", a.replace('\'', "'\\''")))
        .collect();
    let cmd = format!(
        "ulimit {ulimit}; exec '{}' {}",
        env!("CARGO_BIN_EXE_inbetween"),
        quoted.join(" ")
    );
    let o = std::process::Command::new("sh")
        .args(["-c", &cmd])
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs the command with `args`, asserts that it succeeded (the failure
/// names the arguments and shows stderr), and returns its stdout.
pub fn run_ok(args: &[&str]) -> String {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A fixed-seed generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random value of `dim` components in [-scale, scale].
pub fn rvalue(r: &mut ChaCha8Rng, dim: usize, scale: f64) -> DVec4 {
    let mut a = [0.0; 4];
    for x in a.iter_mut().take(dim) {
        *x = r.random_range(-scale..scale);
    }
    DVec4::from_array(a)
}

/// `n` random keys with non-uniform times starting at `t0`, handles/tangents
/// and TCB parameters filled in for every interpolant.
pub fn rkeys(r: &mut ChaCha8Rng, n: usize, dim: usize, scale: f64, t0: f64) -> Vec<Key> {
    let mut t = t0;
    (0..n)
        .map(|_| {
            let v = rvalue(r, dim, scale);
            let tin = rvalue(r, dim, scale);
            let tout = rvalue(r, dim, scale);
            let mut k = Key::from_dvec4(t, v, dim);
            k.tin = Some((tin, dim));
            k.tout = Some((tout, dim));
            k.tcb.tension = r.random_range(-0.8..0.8);
            k.tcb.continuity = r.random_range(-0.8..0.8);
            k.tcb.bias = r.random_range(-0.8..0.8);
            t += r.random_range(0.2..1.5);
            k
        })
        .collect()
}

/// Bezier keys need handles in value space near the key: shift the random
/// handles to sit around the value.
pub fn bezierize(keys: &mut [Key]) {
    for k in keys.iter_mut() {
        let v = k.v;
        for (h, _) in [&mut k.tin, &mut k.tout].into_iter().flatten() {
            *h = v + *h * 0.3;
        }
    }
}

/// Every interpolant with the piecewise ones first.
pub fn all_interpolations() -> Vec<Interpolation> {
    vec![
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::Hermite,
        Interpolation::CatmullRom,
        Interpolation::Cardinal { tension: 0.3 },
        Interpolation::KochanekBartels,
        Interpolation::Bezier,
        Interpolation::Polynomial,
        Interpolation::Lagrange,
        Interpolation::Barycentric,
    ]
}

/// A random track of the given interpolant.
pub fn rtrack(
    r: &mut ChaCha8Rng,
    interp: Interpolation,
    n: usize,
    dim: usize,
    scale: f64,
) -> Track {
    let t0 = r.random_range(-5.0..5.0);
    let mut keys = rkeys(r, n, dim, scale, t0);
    if interp == Interpolation::Bezier {
        bezierize(&mut keys);
    }
    Track::new("random", keys, interp).expect("random track is valid")
}

/// Max absolute component difference.
pub fn maxdiff(a: DVec4, b: DVec4) -> f64 {
    (a - b).abs().max_element()
}

/// The GPU, or `None` with a printed notice when there is none, unless
/// `INBETWEEN_REQUIRE_GPU=1`, where its absence fails the test.
pub fn gpu() -> Option<inbetween::gpu::Gpu> {
    match inbetween::gpu::Gpu::new() {
        Ok(g) => {
            if let Some(i) = g.adapter_info() {
                eprintln!("GPU tests on {} ({:?})", i.name, i.backend);
            }
            Some(g)
        }
        Err(e) => {
            if std::env::var("INBETWEEN_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("INBETWEEN_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// GPU tolerance: a few f32 ulps of the track's extent.
pub const GPU_TOL: f64 = 4e-6;

/// Worst relative error of f32 results against the f64 reference:
/// `(value error / max(extent, |ref|), derivative error / (that / shortest segment))`.
/// `at[i]` is the (track, time) of result i.
pub fn worst(samples: &inbetween::Samples, tracks: &[Track], at: &[(usize, f64)]) -> (f64, f64) {
    let (mut wv, mut wd) = (0.0f64, 0.0f64);
    // per track, once: both walk every key
    let extents: Vec<f64> = tracks.iter().map(Track::extent).collect();
    let min_dts: Vec<f64> = tracks
        .iter()
        .map(|tr| {
            tr.segments()
                .iter()
                .map(|s| s.dt)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    for (i, &(j, t)) in at.iter().enumerate() {
        let tr = &tracks[j];
        let r = tr.eval_full(t);
        let scale = extents[j]
            .max(r.value.abs().max_element())
            .max(f64::MIN_POSITIVE);
        let v = glam::Vec4::from_array(samples.values[i]).as_dvec4();
        wv = wv.max(maxdiff(v, r.value) / scale);
        if !samples.derivs.is_empty() {
            let min_dt = min_dts[j];
            let dscale = if min_dt.is_finite() {
                scale / min_dt
            } else {
                scale
            };
            let d = glam::Vec4::from_array(samples.derivs[i]).as_dvec4();
            wd = wd.max(maxdiff(d, r.d1) / dscale);
        }
    }
    (wv, wd)
}

/// Random piecewise tracks for GPU tests: key counts 1..=max_keys, dims
/// 1..=4, extents 1e-3..1e4, start times in [-100, 100], random extrapolation.
pub fn gpu_tracks(
    r: &mut ChaCha8Rng,
    interp: Interpolation,
    count: usize,
    max_keys: usize,
) -> Vec<Track> {
    use inbetween::Extrapolation::*;
    (0..count)
        .map(|_| {
            let n = r.random_range(1..=max_keys);
            let dim = r.random_range(1..=4);
            let scale = 10f64.powf(r.random_range(-3.0..4.0));
            let t0 = r.random_range(-100.0..100.0);
            let mut keys = rkeys(r, n, dim, scale, t0);
            if interp == Interpolation::Bezier {
                bezierize(&mut keys);
            }
            let e = [Clamp, Linear, Cycle, PingPong][r.random_range(0..4)];
            Track::new("random", keys, interp)
                .unwrap()
                .with_extrapolation(e)
        })
        .collect()
}

/// Every piecewise interpolant.
pub fn piecewise() -> Vec<Interpolation> {
    all_interpolations()
        .into_iter()
        .filter(|i| i.is_piecewise())
        .collect()
}

/// A copy of `tracks` with key 0 of track 0 moved by 1e-3 of its extent
/// (or 1e-3 when the extent is zero): the negative control.
pub fn perturbed(tracks: &[Track]) -> Vec<Track> {
    let mut out = tracks.to_vec();
    let t = &tracks[0];
    let mut keys = t.keys().to_vec();
    let d = 1e-3 * t.extent().max(1.0e-3);
    keys[0].v.x += d;
    if let Some((h, _)) = keys[0].tout.as_mut() {
        h.x += d; // a Bezier handle moves with its key
    }
    out[0] = Track::new(t.name(), keys, t.interpolation())
        .unwrap()
        .with_extrapolation(t.extrapolation());
    out
}

/// The (track, time) of every grid sample of `batch` at `samples` per
/// track, track-major (the order of `Gpu::grid` and the CPU grids).
pub fn grid_at(batch: &inbetween::Batch, samples: usize) -> Vec<(usize, f64)> {
    (0..batch.len())
        .flat_map(|j| (0..samples).map(move |k| (j, k)))
        .map(|(j, k)| (j, batch.grid_time(j, k, samples)))
        .collect()
}

/// Values as `Samples` (no derivatives), for [`worst`].
pub fn values_of(v: &[glam::Vec4]) -> inbetween::Samples {
    inbetween::Samples {
        values: v.iter().map(|x| x.to_array()).collect(),
        derivs: vec![],
    }
}

/// Worst |table − f64 uniform table| / max(L, extent) over all tracks, for
/// tables of `k + 1` entries per track.
pub fn table_error(tables: &[f32], tracks: &[Track], k: usize) -> f64 {
    let mut w = 0.0f64;
    for (j, t) in tracks.iter().enumerate() {
        let reference = inbetween::arclen::ArcTable::gauss(t, k);
        let scale = reference.length().max(t.extent()).max(f64::MIN_POSITIVE);
        for i in 0..=k {
            w = w.max((tables[j * (k + 1) + i] as f64 - reference.s_len[i]).abs() / scale);
        }
    }
    w
}

/// The files under `examples/` whose extension is one of `exts`, sorted:
/// keyframe and glTF files (the crowd files, `crowd.json` and
/// `characters.json`, apart).
pub fn example_files(exts: &[&str]) -> Vec<std::path::PathBuf> {
    let mut v: Vec<std::path::PathBuf> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| exts.contains(&x))
                && p.file_name()
                    .is_some_and(|n| n != "crowd.json" && n != "characters.json")
        })
        .collect();
    v.sort();
    v
}

/// The f64 twin of the f32 and GPU sampler: position and velocity (per
/// unit of τ) at τ with an [`inbetween::arclen::ArcTable::gauss`] table and
/// its Gauss-Legendre Newton steps (`motion`'s rule otherwise).
pub fn gauss_motion(
    path: &Track,
    table: &inbetween::arclen::ArcTable,
    profile: &inbetween::Profile,
    tau: f64,
    newton: usize,
) -> (DVec4, DVec4) {
    use inbetween::arclen::Path;
    let s = profile.sigma(tau);
    let t = table.t_of_s_gauss(path, s, newton);
    let v = path.velocity(t);
    let speed = v.length();
    let dir = if speed > 0.0 { v / speed } else { DVec4::ZERO };
    (
        path.point(t),
        dir * (table.length() * profile.sigma_dot(tau)),
    )
}

/// Crowd agents against the exact constant-speed (or eased) position at
/// the crowd's defaults (256 table intervals, one Newton step), a fraction
/// of max(L, extent): the random tracks' tight turns inside one interval.
pub const CROWD_TOL: f64 = 4e-6;

/// A channel of the keyframe format holding `v` (a number or an array's
/// JSON) from t = 0 to 1 with linear keys.
pub fn still_channel(v: &str) -> String {
    format!(
        r#"{{"interpolation": "linear", "keys": [{{"t": 0, "v": {v}}}, {{"t": 1, "v": {v}}}]}}"#
    )
}

/// A crowd file's text parsed as `crowd.json` in `examples/` (its
/// references resolve there).
pub fn parse_crowd(text: &str) -> inbetween::Result<inbetween::crowd::CrowdFile> {
    inbetween::crowd::file::parse("crowd.json", text, std::path::Path::new("examples"), false)
}

/// The line, column and message of a crowd file that [`parse_crowd`]
/// refuses (panics where it does not refuse it as a file error).
pub fn crowd_refusal(text: &str) -> (usize, usize, String) {
    match parse_crowd(text) {
        Err(inbetween::Error::File {
            line,
            column,
            message,
            ..
        }) => (line, column, message),
        other => panic!("expected a file error, got {:?}", other.map(|c| c.paths)),
    }
}

/// Headless Chromium for the browser tests: the npm modules folder with
/// `puppeteer-core` (`target/browser/node_modules`, or
/// `INBETWEEN_BROWSER_MODULES`) and the browser (`/usr/bin/chromium`, or
/// `INBETWEEN_CHROMIUM`), where node and both are here and `also` holds;
/// `None` with a notice otherwise, a failure instead when the variable
/// `require` is `1` (CI).
pub fn headless_chromium(require: &str, also: &[&str]) -> Option<(String, String)> {
    let modules = std::env::var("INBETWEEN_BROWSER_MODULES")
        .unwrap_or_else(|_| "target/browser/node_modules".into());
    let chromium =
        std::env::var("INBETWEEN_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let node = std::process::Command::new("node").arg("--version").output();
    let mut need = vec![format!("{modules}/puppeteer-core"), chromium.clone()];
    need.extend(also.iter().map(|s| s.to_string()));
    let have = node.is_ok_and(|o| o.status.success())
        && need.iter().all(|p| std::path::Path::new(p).exists());
    if !have {
        assert!(
            std::env::var(require).as_deref() != Ok("1"),
            "{require}=1 but node or one of {need:?} is missing"
        );
        eprintln!(
            "no headless Chromium here (node, {need:?}): skipped; `apt-get install chromium` and `npm install --prefix target/browser puppeteer-core` bring it, web/build.sh the package"
        );
        return None;
    }
    Some((modules, chromium))
}
