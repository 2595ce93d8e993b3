//! Accessor data as the specification defines it: dense elements from a
//! buffer view (all zeros where the accessor has none), then a sparse
//! accessor's substitutions; integer components decoded by the
//! specification's formulas. Every byte read is bounds-checked first.

use ::gltf::accessor::DataType;

/// The bytes of buffer view `view`, checked to lie inside its buffer.
fn view_bytes<'b>(view: &::gltf::buffer::View, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], String> {
    let data = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {} names a missing buffer", view.index()))?;
    let end = view
        .offset()
        .checked_add(view.length())
        .ok_or_else(|| format!("buffer view {} overflows", view.index()))?;
    data.get(view.offset()..end).ok_or_else(|| {
        format!(
            "buffer view {} ends at byte {end}, its buffer has {}",
            view.index(),
            data.len()
        )
    })
}

/// Bytes of one component.
fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// One component at the start of `b`: floats as they are; integers as
/// the specification decodes them when `normalized` (`max(c / 127, −1)`
/// for i8, `c / 255` for u8, `max(c / 32767, −1)` for i16, `c / 65535` for
/// u16), else as the integer.
fn component(b: &[u8], t: DataType, normalized: bool) -> f64 {
    let (c, scale) = match t {
        DataType::F32 => return f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        DataType::I8 => (f64::from(b[0] as i8), 127.0),
        DataType::U8 => (f64::from(b[0]), 255.0),
        DataType::I16 => (f64::from(i16::from_le_bytes([b[0], b[1]])), 32767.0),
        DataType::U16 => (f64::from(u16::from_le_bytes([b[0], b[1]])), 65535.0),
        DataType::U32 => (f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])), 1.0),
    };
    if normalized { (c / scale).max(-1.0) } else { c }
}

/// Reads `count` elements of `comps` components of type `t` from `bytes`
/// at `offset`, `stride` apart, into `out` (as long as that); `what` names
/// the data in errors.
#[allow(clippy::too_many_arguments)]
fn read_elements(
    bytes: &[u8],
    offset: usize,
    stride: Option<usize>,
    count: usize,
    comps: usize,
    t: DataType,
    normalized: bool,
    what: &str,
    out: &mut [f64],
) -> Result<(), String> {
    let cs = component_size(t);
    let elem = cs * comps;
    let stride = stride.unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "{what}: byteStride {stride} is less than its element of {elem} bytes"
        ));
    }
    if count > 0 {
        let last = stride
            .checked_mul(count - 1)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem))
            .ok_or_else(|| format!("{what}: its byte range overflows"))?;
        if last > bytes.len() {
            return Err(format!(
                "{what} reads {last} bytes from a {}-byte buffer view",
                bytes.len()
            ));
        }
    }
    for (i, o) in out.chunks_exact_mut(comps).take(count).enumerate() {
        let at = offset + i * stride;
        for (c, slot) in o.iter_mut().enumerate() {
            *slot = component(&bytes[at + c * cs..], t, normalized);
        }
    }
    Ok(())
}

/// Accessor `acc`'s elements, `count × components` numbers, component by
/// component: its buffer view's (zeros without one), with a sparse
/// accessor's values put at its indices (which must increase strictly and
/// lie below `count`). Errors name the accessor and what is wrong.
pub(super) fn read(acc: &::gltf::Accessor, buffers: &[Vec<u8>]) -> Result<Vec<f64>, String> {
    let comps = acc.dimensions().multiplicity();
    let count = acc.count();
    let t = acc.data_type();
    let total = count
        .checked_mul(comps)
        .ok_or_else(|| format!("accessor {}: count {count} overflows", acc.index()))?;
    let mut out = vec![0.0; total];
    let name = format!("accessor {}", acc.index());
    if let Some(view) = acc.view() {
        let bytes = view_bytes(&view, buffers)?;
        read_elements(
            bytes,
            acc.offset(),
            view.stride(),
            count,
            comps,
            t,
            acc.normalized(),
            &name,
            &mut out,
        )?;
    }
    if let Some(sp) = acc.sparse() {
        let n = sp.count();
        if n > count {
            return Err(format!("{name}: {n} sparse values for {count} elements"));
        }
        let iv = sp.indices();
        let itype = match iv.index_type() {
            ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let mut idx = vec![0.0; n];
        read_elements(
            view_bytes(&iv.view(), buffers)?,
            iv.offset(),
            None,
            n,
            1,
            itype,
            false,
            &format!("{name}'s sparse indices"),
            &mut idx,
        )?;
        let mut vals = vec![0.0; n * comps];
        let vv = sp.values();
        read_elements(
            view_bytes(&vv.view(), buffers)?,
            vv.offset(),
            None,
            n,
            comps,
            t,
            acc.normalized(),
            &format!("{name}'s sparse values"),
            &mut vals,
        )?;
        let mut prev: Option<usize> = None;
        for (k, &i) in idx.iter().enumerate() {
            let i = i as usize;
            if i >= count || prev.is_some_and(|p| i <= p) {
                return Err(format!(
                    "{name}: sparse index {k} is {i}; indices increase strictly and stay below {count}"
                ));
            }
            prev = Some(i);
            out[i * comps..(i + 1) * comps].copy_from_slice(&vals[k * comps..(k + 1) * comps]);
        }
    }
    Ok(out)
}
