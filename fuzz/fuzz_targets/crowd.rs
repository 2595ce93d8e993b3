//! Arbitrary bytes to the crowd-file parser; whatever loads is evaluated
//! at several frame times on the CPU, with its particles.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    inbetween::fuzzing::exercise_crowd(data);
});
