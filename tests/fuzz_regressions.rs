//! The fuzzers' interesting inputs (minimized corpora and any input that
//! ever crashed), replayed through the same exercises in `cargo test`.

/// Replays every input of `dir` through `f`; the count. With
/// `INBETWEEN_REPLAY_SLOWEST=N` set, prints the N slowest inputs.
fn replay(dir: &str, f: fn(&[u8])) -> usize {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut took = vec![];
    for p in &files {
        let data = std::fs::read(p).unwrap();
        let t = std::time::Instant::now();
        f(&data);
        took.push((t.elapsed().as_secs_f64(), p.display().to_string()));
    }
    if let Some(k) = std::env::var("INBETWEEN_REPLAY_SLOWEST")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        took.sort_by(|a, b| b.0.total_cmp(&a.0));
        let total: f64 = took.iter().map(|t| t.0).sum();
        println!("{dir}: {} inputs, {total:.2} s", took.len());
        for (s, p) in took.iter().take(k) {
            println!("{s:8.3} s  {p}");
        }
    }
    files.len()
}

#[test]
fn json_corpus_replays_without_panics() {
    let n = replay("tests/data/fuzz/json", inbetween::fuzzing::exercise_json);
    assert!(n >= 10, "the corpus is there: {n} inputs");
}

#[test]
fn tracks_corpus_replays_without_panics() {
    let n = replay(
        "tests/data/fuzz/tracks",
        inbetween::fuzzing::exercise_track_bytes,
    );
    assert!(n >= 10, "the corpus is there: {n} inputs");
}

#[test]
fn gltf_corpus_replays_without_panics() {
    // the importer guards the gltf crate's parser with catch_unwind; a
    // panic caught there must still fail this test (the fuzzer aborts on
    // it), so count them
    use std::sync::atomic::{AtomicUsize, Ordering};
    static PANICS: AtomicUsize = AtomicUsize::new(0);
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        previous(info);
    }));
    let n = replay("tests/data/fuzz/gltf", inbetween::fuzzing::exercise_gltf);
    assert!(n >= 5, "the corpus is there: {n} inputs");
    assert_eq!(PANICS.load(Ordering::SeqCst), 0, "a panic, caught or not");
}

#[test]
fn crowd_corpus_replays_without_panics() {
    // (references resolve inside examples/, as the fuzz target's do)
    let n = replay("tests/data/fuzz/crowd", inbetween::fuzzing::exercise_crowd);
    assert!(n >= 5, "the corpus is there: {n} inputs");
    // the seeds load: the exercise is not rejecting everything
    for seed in ["seed-example", "seed-particles", "seed-agents"] {
        let text = std::fs::read_to_string(format!("tests/data/fuzz/crowd/{seed}")).unwrap();
        let parsed =
            inbetween::crowd::file::parse(seed, &text, std::path::Path::new("examples"), false);
        assert!(parsed.is_ok(), "{seed}: {:?}", parsed.err());
    }
}
