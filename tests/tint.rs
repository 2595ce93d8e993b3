//! Every WGSL module the crate composes, under Chromium's WebGPU compiler
//! (Tint) as well as naga: `inbetween info --wgsl DIR` writes the modules
//! and the compute pipelines the crate makes of them, and
//! `tests/browser/tint.cjs` compiles each in headless Chromium (SwiftShader)
//! and creates every pipeline with the crate's own bind group layout on a
//! device with WebGPU's default limits. Any message fails, naming module,
//! line and entry point; a module with a constant NaN must be rejected.
//!
//! Needs node, Debian's `chromium` (or `INBETWEEN_CHROMIUM`) and the npm
//! package `puppeteer-core` in `target/browser/node_modules` (or
//! `INBETWEEN_BROWSER_MODULES`); without them the test says so and passes,
//! unless `INBETWEEN_REQUIRE_TINT=1` (CI).

mod common;
use common::*;

#[test]
fn every_module_and_pipeline_passes_tint_at_webgpu_default_limits() {
    let Some((modules, chromium)) = headless_chromium("INBETWEEN_REQUIRE_TINT", &[]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = run_ok(&["info", "--wgsl", dir.path().to_str().unwrap()]);
    assert!(out.contains("compute pipelines"), "{out}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("pipelines.json")).unwrap())
            .unwrap();
    // what the check is given is what the crate makes
    let pipelines = manifest["pipelines"].as_array().unwrap();
    let entries: Vec<&str> = pipelines
        .iter()
        .map(|p| p["entry"].as_str().unwrap())
        .collect();
    for want in [
        "grid",
        "grid_staged",
        "build_tables",
        "sample",
        "crowd",
        "crowd_particles",
    ] {
        assert!(entries.contains(&want), "{want} not in {entries:?}");
    }
    for (name, src) in inbetween::gpu::shaders::all() {
        assert_eq!(
            std::fs::read_to_string(dir.path().join(name)).unwrap(),
            src,
            "{name}"
        );
    }
    let run = std::process::Command::new("node")
        .args([
            "tests/browser/tint.cjs",
            dir.path().to_str().unwrap(),
            &modules,
            &chromium,
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "no report ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&run.stderr)
        )
    });
    assert!(report["fatal"].is_null(), "{}", report["fatal"]);
    let mut problems = vec![];
    for m in report["modules"].as_array().unwrap() {
        for msg in m["messages"].as_array().unwrap() {
            problems.push(msg.as_str().unwrap().to_string());
        }
    }
    let made = report["pipelines"].as_array().unwrap();
    for p in made {
        for msg in p["messages"].as_array().unwrap() {
            problems.push(format!(
                "{} entry point {} (constants: {}): {}",
                p["module"].as_str().unwrap(),
                p["entry"].as_str().unwrap(),
                p["constants"].as_str().unwrap(),
                msg.as_str().unwrap()
            ));
        }
    }
    assert!(problems.is_empty(), "Tint: {}", problems.join("\n"));
    // every pipeline, and each rotation-free variant, was made
    let variants: usize = pipelines
        .iter()
        .map(|p| 1 + p["rotation_free"].as_bool().unwrap() as usize)
        .sum();
    assert_eq!(made.len(), variants);
    assert_eq!(
        report["modules"].as_array().unwrap().len(),
        manifest["modules"].as_array().unwrap().len()
    );
    // negative control: Tint refuses a constant NaN (which naga accepts)
    let control: Vec<&str> = report["control"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert!(
        control
            .iter()
            .any(|m| m.contains("nan cannot be represented")),
        "{control:?}"
    );
    assert!(run.status.success(), "{stdout}");
    println!(
        "Tint ({}): {} modules, {} pipelines, no messages",
        report["adapter"].as_str().unwrap_or("?"),
        report["modules"].as_array().unwrap().len(),
        made.len()
    );
}
