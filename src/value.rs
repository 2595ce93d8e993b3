//! Values of 1 to 4 components.
//!
//! Internally every value is a [`DVec4`] whose unused components are zero; the
//! [`Value`] trait converts the user's types (f32, f64, glam's `Vec2/3/4` and
//! `DVec2/3/4`) to and from that form.

use glam::{DVec2, DVec3, DVec4, Vec2, Vec3, Vec4};

/// A key value type: a scalar or a glam vector of up to 4 components.
///
/// `from_dvec4` drops the components beyond [`Value::DIM`]; the f32 types
/// round to nearest.
pub trait Value: Copy {
    /// Number of components, 1 to 4.
    const DIM: usize;
    /// The value as 4 f64 components, the unused ones zero.
    fn to_dvec4(self) -> DVec4;
    /// The value from 4 f64 components (the ones past `DIM` are ignored).
    fn from_dvec4(v: DVec4) -> Self;
}

impl Value for f64 {
    const DIM: usize = 1;
    fn to_dvec4(self) -> DVec4 {
        DVec4::new(self, 0.0, 0.0, 0.0)
    }
    fn from_dvec4(v: DVec4) -> Self {
        v.x
    }
}
impl Value for f32 {
    const DIM: usize = 1;
    fn to_dvec4(self) -> DVec4 {
        DVec4::new(self as f64, 0.0, 0.0, 0.0)
    }
    fn from_dvec4(v: DVec4) -> Self {
        v.x as f32
    }
}
impl Value for DVec2 {
    const DIM: usize = 2;
    fn to_dvec4(self) -> DVec4 {
        self.extend(0.0).extend(0.0)
    }
    fn from_dvec4(v: DVec4) -> Self {
        v.truncate().truncate()
    }
}
impl Value for DVec3 {
    const DIM: usize = 3;
    fn to_dvec4(self) -> DVec4 {
        self.extend(0.0)
    }
    fn from_dvec4(v: DVec4) -> Self {
        v.truncate()
    }
}
impl Value for DVec4 {
    const DIM: usize = 4;
    fn to_dvec4(self) -> DVec4 {
        self
    }
    fn from_dvec4(v: DVec4) -> Self {
        v
    }
}
impl Value for Vec2 {
    const DIM: usize = 2;
    fn to_dvec4(self) -> DVec4 {
        self.as_dvec2().to_dvec4()
    }
    fn from_dvec4(v: DVec4) -> Self {
        DVec2::from_dvec4(v).as_vec2()
    }
}
impl Value for Vec3 {
    const DIM: usize = 3;
    fn to_dvec4(self) -> DVec4 {
        self.as_dvec3().to_dvec4()
    }
    fn from_dvec4(v: DVec4) -> Self {
        DVec3::from_dvec4(v).as_vec3()
    }
}
impl Value for Vec4 {
    const DIM: usize = 4;
    fn to_dvec4(self) -> DVec4 {
        self.as_dvec4()
    }
    fn from_dvec4(v: DVec4) -> Self {
        v.as_vec4()
    }
}

/// The first `dim` components of `v` as a slice-friendly array.
pub fn components(v: DVec4, dim: usize) -> Vec<f64> {
    v.to_array()[..dim.min(4)].to_vec()
}

/// A value from up to 4 components; `None` for 0 or more than 4.
pub fn from_components(c: &[f64]) -> Option<DVec4> {
    if c.is_empty() || c.len() > 4 {
        return None;
    }
    let mut a = [0.0; 4];
    a[..c.len()].copy_from_slice(c);
    Some(DVec4::from_array(a))
}
