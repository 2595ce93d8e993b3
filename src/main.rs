//! The `inbetween` command.

use glam::DVec3;
use inbetween::{Clip, Interpolation, Key, Track};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let keys = [
        (0.0, DVec3::new(0.0, 0.0, 0.0)),
        (1.5, DVec3::new(4.0, 2.0, 0.0)),
        (3.0, DVec3::new(6.0, 0.0, 1.0)),
        (4.0, DVec3::new(5.0, -2.0, 1.0)),
    ];
    let mut clip = Clip::new();
    for interp in [
        Interpolation::Linear,
        Interpolation::CatmullRom,
        Interpolation::KochanekBartels,
        Interpolation::Barycentric,
    ] {
        let k = keys.iter().map(|&(t, v)| Key::new(t, v)).collect();
        let mut tr = Track::new(interp.name(), k, interp)?;
        tr.set_extrapolation(inbetween::Extrapolation::Clamp);
        clip.insert(tr)?;
    }
    print!("t");
    for c in clip.channels() {
        print!(",{0}.x,{0}.y,{0}.z", c.name());
    }
    println!();
    for i in 0..=16 {
        let t = 4.0 * i as f64 / 16.0;
        print!("{t}");
        for (_, v) in clip.eval(t) {
            print!(",{},{},{}", v.x, v.y, v.z);
        }
        println!();
    }
    Ok(())
}
