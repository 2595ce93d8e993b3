//! The fuzzers' interesting inputs (minimized corpora and any input that
//! ever crashed), replayed through the same exercises in `cargo test`.

fn replay(dir: &str, f: fn(&[u8])) -> usize {
    let mut n = 0;
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for p in files {
        let data = std::fs::read(&p).unwrap();
        f(&data);
        n += 1;
    }
    n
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
    let n = replay("tests/data/fuzz/gltf", inbetween::fuzzing::exercise_gltf);
    assert!(n >= 2, "the corpus is there: {n} inputs");
}
