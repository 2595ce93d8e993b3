//! Arbitrary well-formed tracks: key counts, times and values from raw f64
//! bit patterns (subnormals, huge and tiny magnitudes, NaN), every
//! interpolant and extrapolation, through evaluation, arc length and sampling.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    inbetween::fuzzing::exercise_track_bytes(data);
});
