//! The library in the browser: the JavaScript package (`web/pkg`, made by
//! `web/build.sh`: the crate for wasm32-unknown-unknown on wgpu's WebGPU
//! backend) and the page (`web/index.html`) in headless Chromium on
//! SwiftShader, driven by `tests/browser/web.cjs`, against the native
//! crate: `crowd.frame(t)` (WebGPU) and `crowd.frameCpu(t)` of
//! `examples/crowd.json` at five times within 1e-5 of the crowd's extent
//! of the native CPU frame (particles' alive flags exactly, away from their
//! births and deaths), `evalTracks(examples/walk.json)` within 1e-6 of its
//! extent of the native f64 evaluation, drawn frames that are not blank and
//! change over time, the page drawing live, and a bad crowd file's message
//! (file:line:column) as an exception and on the page.
//!
//! Needs what `tests/tint.rs` needs and `web/pkg` (run `web/build.sh`
//! first: it needs the wasm32 target and wasm-bindgen-cli); without them
//! the test says so and passes, unless `INBETWEEN_REQUIRE_WEB=1` (CI). The
//! page's screenshot goes to `target/web.png` (`docs/web.png` with
//! `INBETWEEN_WRITE_SCREENSHOT=1`).

mod common;
use common::*;
use std::path::Path;

const TIMES: [f64; 5] = [0.5, 1.7, 3.2, 5.9, 8.3];

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn the_package_and_the_page_agree_with_the_native_crate_in_headless_chromium() {
    let need = ["web/pkg/inbetween_web.js", "web/examples/crowd.json"];
    let Some((modules, chromium)) = headless_chromium("INBETWEEN_REQUIRE_WEB", &need) else {
        return;
    };
    let shot = if std::env::var("INBETWEEN_WRITE_SCREENSHOT").as_deref() == Ok("1") {
        "docs/web.png"
    } else {
        "target/web.png"
    };
    let mut args = vec![
        "tests/browser/web.cjs".to_string(),
        modules,
        chromium,
        shot.to_string(),
    ];
    args.extend(TIMES.iter().map(|t| t.to_string()));
    let run = std::process::Command::new("node")
        .args(&args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(&stdout).unwrap();

    // the native crate: the same file, its CPU frame (the f32 mirror)
    let cf = inbetween::crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    let c = &cf.crowd;
    let n = c.agents().len();
    assert_eq!(r["agents"].as_u64().unwrap() as usize, n);
    let native: Vec<_> = TIMES.iter().map(|&t| c.eval_cpu(t).unwrap()).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for f in &native {
        for p in &f.values {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k] as f64);
                hi[k] = hi[k].max(p[k] as f64);
            }
        }
    }
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let off = |got: &[f64], want: &inbetween::Samples| {
        want.values
            .iter()
            .enumerate()
            .map(|(i, p)| {
                (0..4)
                    .map(|k| (got[4 * i + k] - p[k] as f64).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
            / extent
    };
    let (mut gpu, mut cpu, mut flags, mut attr) = (0.0f64, 0.0f64, 0usize, 0.0f64);
    for (j, &t) in TIMES.iter().enumerate() {
        let f = &r["frames"][j];
        assert_eq!(f["time"].as_f64().unwrap(), t);
        gpu = gpu.max(off(&floats(&f["positions"]), &native[j]));
        cpu = cpu.max(off(&floats(&r["cpu"][j]["positions"]), &native[j]));
        // who is alive, exactly, away from the births and deaths, and the
        // attributes of the living
        let want = cf.particles_at(t).unwrap();
        let got = floats(&f["alive"]);
        let attrs = floats(&f["attributes"]);
        let w = f["width"].as_u64().unwrap() as usize;
        assert_eq!((got.len(), w, attrs.len()), (n, want.width, n * want.width));
        for (i, a) in c.agents().iter().enumerate() {
            let near = (t - a.start).abs() < 1e-4 || (t - a.start - a.duration).abs() < 1e-4;
            if !near {
                assert_eq!(got[i] != 0.0, want.alive[i], "agent {i} at {t}");
                flags += 1;
                for k in 0..w {
                    let (g, v) = (attrs[i * w + k], want.values[i * w + k] as f64);
                    if v.is_nan() {
                        assert!(g.is_nan(), "agent {i} attribute {k}: {g}, not NaN");
                    } else {
                        attr = attr.max((g - v).abs());
                    }
                }
            }
        }
    }
    // negative control: the native frame a hundredth of a second later
    let later: Vec<_> = TIMES
        .iter()
        .map(|&t| c.eval_cpu(t + 0.01).unwrap())
        .collect();
    let control = (0..TIMES.len())
        .map(|j| off(&floats(&r["frames"][j]["positions"]), &later[j]))
        .fold(0.0, f64::max);
    println!(
        "crowd.frame (WebGPU, SwiftShader) {gpu:.1e}, frameCpu (wasm) {cpu:.1e} of the extent {extent:.1} from the native CPU frame; {flags} alive flags equal, attributes within {attr:.1e}; a frame 0.01 s later {control:.1e}"
    );
    assert!(attr <= 1e-5, "particle attributes {attr:e} off");
    assert!(gpu <= 1e-5, "WebGPU frames {gpu:e} of the extent off");
    assert!(cpu <= 1e-5, "wasm CPU frames {cpu:e} of the extent off");
    assert!(control > 1e-4, "negative control {control:e}");

    // evalTracks against the native f64 evaluation
    let doc = inbetween::json::load(Path::new("examples/walk.json")).unwrap();
    let tracks: Vec<&inbetween::Track> = doc.clip.channels().collect();
    let got = floats(&r["eval"]["values"]);
    let mut want = vec![];
    for &t in &TIMES {
        for tr in &tracks {
            want.extend(tr.eval(t).to_array()[..tr.dim()].iter().copied());
        }
    }
    assert_eq!(got.len(), want.len());
    let span = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1.0);
    let e = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / span;
    assert!(e <= 1e-6, "evalTracks {e:e}");

    // drawing: not blank, and the frames differ
    let d = &r["drawn"];
    let (lit, changed) = (d["lit"].as_u64().unwrap(), d["changed"].as_u64().unwrap());
    assert!(lit > 200, "{d}");
    assert!(changed > 100, "{d}");
    // the page draws live and shows a bad file's message
    let page = &r["page"];
    assert_eq!(page["state"], "drawing", "{page}");
    let frames = floats(&page["frames"]);
    assert!(frames[1] > frames[0], "{page}");
    assert_eq!(page["screenshots_differ"], true, "{page}");
    for msg in [&r["error"], &r["page_error"]] {
        let msg = msg.as_str().unwrap_or("");
        assert!(msg.starts_with("crowd.json:2:18:"), "{msg}");
    }
    let s = &r["speed"];
    let agents = s["agents"].as_f64().unwrap();
    // the same crowd natively, on this machine's GPU (lavapipe in CI)
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("examples/crowd.json").unwrap()).unwrap();
    doc["emitters"][0]["count"] = 20000.into();
    let big =
        inbetween::crowd::file::parse("crowd.json", &doc.to_string(), Path::new("examples"), false)
            .unwrap();
    assert_eq!(big.crowd.agents().len() as f64, agents);
    let native = inbetween::gpu::Gpu::new().ok().map(|g| {
        let mut up = g.upload_crowd_file(&big).unwrap();
        g.crowd_frame(&mut up, 0.0).unwrap();
        g.read_frame(&mut up).unwrap();
        let t0 = std::time::Instant::now();
        for k in 1..=10 {
            g.crowd_frame(&mut up, k as f64 * 0.1).unwrap();
            g.read_frame(&mut up).unwrap();
        }
        let name = g.adapter_info().map(|i| i.name.clone()).unwrap_or_default();
        (name, t0.elapsed().as_secs_f64() / 10.0)
    });
    if let Some((name, sec)) = &native {
        println!(
            "native {name}: the same crowd's frame with the readback {:.1} ms ({:.2e} agents/s)",
            1e3 * sec,
            agents / sec
        );
    }
    println!(
        "Chromium (SwiftShader WebGPU): {} agents, crowd.frame {:.1} ms ({:.2e} agents/s with the readback), crowd.draw {:.1} ms ({:.2e} agents/s); page: {}; {} drawn pixels lit, {} changed",
        agents,
        1e3 * s["frame_s"].as_f64().unwrap(),
        agents / s["frame_s"].as_f64().unwrap(),
        1e3 * s["draw_s"].as_f64().unwrap(),
        agents / s["draw_s"].as_f64().unwrap(),
        page["readout"],
        lit,
        changed
    );
}
