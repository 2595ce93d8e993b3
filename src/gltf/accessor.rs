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
    fits(bytes.len(), offset, stride, count, comps, t, what)?;
    let cs = component_size(t);
    let stride = stride.unwrap_or(cs * comps);
    for (i, o) in out.chunks_exact_mut(comps).take(count).enumerate() {
        let at = offset + i * stride;
        for (c, slot) in o.iter_mut().enumerate() {
            *slot = component(&bytes[at + c * cs..], t, normalized);
        }
    }
    Ok(())
}

/// The most numbers (elements × components) an accessor without a buffer
/// view is read to: 2²⁷, 1 GiB of f64 (its count is bounded by nothing in
/// the file; an 898-byte file declared 10⁹).
pub const MAX_ZEROS: usize = 1 << 27;

/// The type of a sparse accessor's indices.
fn index_type(iv: &::gltf::accessor::sparse::Indices) -> DataType {
    match iv.index_type() {
        ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
        ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
        ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
    }
}

/// `n` zeros, or an error naming `what` and the memory it would take.
fn zeros(n: usize, what: &str) -> Result<Vec<f64>, String> {
    let mut v = crate::error::try_vec(n, what).map_err(|e| format!("{what}: {e}"))?;
    v.resize(n, 0.0);
    Ok(v)
}

/// Whether `count` elements of `comps` components of type `t` from byte
/// `offset` with `stride` (the element's size without one) fit in a buffer
/// view of `len` bytes: checked by [`read`] before anything is allocated,
/// and by [`read_elements`].
fn fits(
    len: usize,
    offset: usize,
    stride: Option<usize>,
    count: usize,
    comps: usize,
    t: DataType,
    what: &str,
) -> Result<(), String> {
    let elem = component_size(t) * comps;
    let stride = stride.unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "{what}: byteStride {stride} is less than its element of {elem} bytes"
        ));
    }
    if count == 0 {
        return Ok(());
    }
    let last = stride
        .checked_mul(count - 1)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(elem))
        .ok_or_else(|| format!("{what}: its byte range overflows"))?;
    if last > len {
        return Err(format!(
            "{what} reads {last} bytes from a {len}-byte buffer view"
        ));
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
    let name = format!("accessor {}", acc.index());
    // every byte range checked before anything is allocated
    if let Some(view) = acc.view() {
        let bytes = view_bytes(&view, buffers)?;
        fits(
            bytes.len(),
            acc.offset(),
            view.stride(),
            count,
            comps,
            t,
            &name,
        )?;
    }
    let sparse = acc.sparse();
    if let Some(sp) = &sparse {
        let n = sp.count();
        if n > count {
            return Err(format!("{name}: {n} sparse values for {count} elements"));
        }
        let (iv, vv) = (sp.indices(), sp.values());
        let itype = index_type(&iv);
        let ib = view_bytes(&iv.view(), buffers)?;
        fits(
            ib.len(),
            iv.offset(),
            None,
            n,
            1,
            itype,
            &format!("{name}'s sparse indices"),
        )?;
        let vb = view_bytes(&vv.view(), buffers)?;
        fits(
            vb.len(),
            vv.offset(),
            None,
            n,
            comps,
            t,
            &format!("{name}'s sparse values"),
        )?;
    }
    // without a buffer view the count is bounded by nothing in the file
    if acc.view().is_none() && total > MAX_ZEROS {
        return Err(format!(
            "{name}: {count} elements without a buffer view (zeros but for its sparse values): at most {MAX_ZEROS} numbers are read so"
        ));
    }
    let mut out = zeros(total, &name)?;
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
    if let Some(sp) = sparse {
        let n = sp.count();
        let iv = sp.indices();
        let itype = index_type(&iv);
        let mut idx = zeros(n, &name)?;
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
        let mut vals = zeros(n * comps, &name)?;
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
