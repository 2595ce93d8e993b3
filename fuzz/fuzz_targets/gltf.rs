//! Arbitrary bytes to the glTF importer; whatever loads is evaluated on the
//! CPU (f64 channels, the f32 mirror, transform clips).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    inbetween::fuzzing::exercise_gltf(data);
});
