//! Cubic arc length (`segment_length` one curve at a time, and the batch
//! `lengths`) against kurbo's `arclen` at equal accuracy: the same
//! random 2-D cubics (control points uniform in [-10, 10]²), one thread,
//! best of five, at 1e-3, 1e-6 and 1e-9.
//! `cargo run --release --example arclen_vs_kurbo`; with `profile ACC`
//! it runs only the batch `lengths` at that accuracy for about five
//! seconds (for a profiler's account of its stages).
use inbetween::{arclen, segment::CubicSegment, workloads};
use kurbo::ParamCurveArclen;
use std::hint::black_box;
use std::time::Instant;

fn best(mut f: impl FnMut()) -> f64 {
    (0..5)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let n = 20_000;
    let cubics = workloads::cubics(n, 3);
    let segs: Vec<CubicSegment> = cubics
        .iter()
        .map(|c| CubicSegment::from_bezier(0.0, 1.0, c.map(|p| p.extend(0.0).extend(0.0))))
        .collect();
    let args: Vec<String> = std::env::args().collect();
    if let [_, mode, acc] = &args[..]
        && mode == "profile"
    {
        let acc: f64 = acc.parse().expect("an accuracy");
        let mut out = vec![0.0; n];
        let t = Instant::now();
        let mut runs = 0u64;
        while t.elapsed().as_secs_f64() < 5.0 {
            arclen::lengths(&segs, acc, &mut out);
            black_box(&out);
            runs += 1;
        }
        let per = t.elapsed().as_secs_f64() / (runs as f64 * n as f64);
        println!(
            "lengths at {acc:e}: {:.1} ns a curve over {runs} runs",
            per * 1e9
        );
        return;
    }
    let kb = workloads::kurbo_cubics(&cubics);
    for acc in [1e-3, 1e-6, 1e-9] {
        let ours = best(|| {
            black_box(
                segs.iter()
                    .map(|s| arclen::segment_length(s, 0.0, 1.0, acc))
                    .sum::<f64>(),
            );
        });
        let mut out = vec![0.0; n];
        let batch = best(|| {
            arclen::lengths(&segs, acc, &mut out);
            black_box(&out);
        });
        let theirs = best(|| {
            black_box(kb.iter().map(|c| c.arclen(acc)).sum::<f64>());
        });
        println!(
            "accuracy {acc:e}: inbetween {:.3e} curves/s ({:.2}× kurbo), lengths {:.3e} curves/s ({:.2}× kurbo), kurbo {:.3e} curves/s",
            n as f64 / ours,
            theirs / ours,
            n as f64 / batch,
            theirs / batch,
            n as f64 / theirs,
        );
    }
}
