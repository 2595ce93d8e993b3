//! With no matching adapter, `Gpu::new` is an error that says how to get one.
//! (Its own test binary: it sets an environment variable.)

#[test]
fn no_adapter_is_a_clear_error() {
    // SAFETY: this binary runs this one test; nothing else reads the environment concurrently.
    unsafe { std::env::set_var("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere") };
    let e = inbetween::gpu::Gpu::new()
        .err()
        .expect("no adapter has that name");
    assert!(matches!(e, inbetween::Error::NoAdapter(_)), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("apt-get install mesa-vulkan-drivers"), "{msg}");
    assert!(msg.contains("no-such-adapter-anywhere"), "{msg}");
}
