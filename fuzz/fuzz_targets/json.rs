//! Arbitrary bytes to the JSON loader; whatever loads is evaluated,
//! measured and sampled on the CPU.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    inbetween::fuzzing::exercise_json(data);
});
