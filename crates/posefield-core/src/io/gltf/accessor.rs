//! Buffers and accessors: every index checked, every byte range checked against the data it
//! reads, so that a broken file gives an error naming the accessor rather than a panic.

use std::borrow::Cow;

use super::json::{Accessor, Root};
use crate::error::{Error, Result};

/// Loads an external buffer by its URI (relative to the glTF file); `parse` has none.
pub(crate) type Resolve<'r> = &'r dyn Fn(&str) -> std::result::Result<Vec<u8>, String>;

/// The buffers the reader needs, loaded once.
pub(crate) struct Buffers<'a> {
    root: &'a Root,
    data: Vec<Option<Cow<'a, [u8]>>>,
    file: &'a str,
    /// Most elements an accessor without a buffer view (all zeros) may have.
    zero_limit: u64,
}

/// What an accessor must hold.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    Scalar,
    Vec3,
    Vec4,
    Mat4,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Scalar => "SCALAR",
            Kind::Vec3 => "VEC3",
            Kind::Vec4 => "VEC4",
            Kind::Mat4 => "MAT4",
        }
    }

    /// Components per element.
    pub fn width(self) -> usize {
        match self {
            Kind::Scalar => 1,
            Kind::Vec3 => 3,
            Kind::Vec4 => 4,
            Kind::Mat4 => 16,
        }
    }
}

const FLOAT: u32 = 5126;

/// Bytes per component of a glTF component type, and its name.
fn component(kind: u32) -> Option<(u64, &'static str)> {
    match kind {
        5120 => Some((1, "BYTE")),
        5121 => Some((1, "UNSIGNED_BYTE")),
        5122 => Some((2, "SHORT")),
        5123 => Some((2, "UNSIGNED_SHORT")),
        5125 => Some((4, "UNSIGNED_INT")),
        FLOAT => Some((4, "FLOAT")),
        _ => None,
    }
}

impl<'a> Buffers<'a> {
    /// Loads the buffers that `accessors` read from: the GLB's BIN chunk, base64 data URIs or
    /// files beside the glTF (through `resolve`).
    pub fn load(
        root: &'a Root,
        accessors: &[usize],
        bin: Option<&'a [u8]>,
        file: &'a str,
        file_size: usize,
        resolve: Resolve,
    ) -> Result<Buffers<'a>> {
        let mut buffers = Buffers {
            root,
            data: vec![None; root.buffers.len()],
            file,
            zero_limit: (file_size as u64).saturating_mul(16).max(1 << 16),
        };
        for &a in accessors {
            let Some(view) = root.accessors.get(a).and_then(|a| a.buffer_view) else {
                continue;
            };
            let Some(view) = root.buffer_views.get(view) else {
                continue;
            };
            let b = view.buffer;
            if b < buffers.data.len() && buffers.data[b].is_none() {
                buffers.data[b] = Some(buffers.load_one(b, bin, resolve)?);
            }
        }
        Ok(buffers)
    }

    /// Bytes of buffer data held beyond the file itself (decoded data URIs, external files).
    pub fn size(&self) -> usize {
        self.data
            .iter()
            .flatten()
            .map(|d| match d {
                Cow::Owned(d) => d.len(),
                Cow::Borrowed(_) => 0,
            })
            .sum()
    }

    fn error(&self, message: String) -> Error {
        Error::gltf(self.file, message)
    }

    fn load_one(&self, b: usize, bin: Option<&'a [u8]>, resolve: Resolve) -> Result<Cow<'a, [u8]>> {
        let buffer = &self.root.buffers[b];
        let data: Cow<[u8]> = match &buffer.uri {
            None if b == 0 => Cow::Borrowed(bin.ok_or_else(|| {
                self.error("buffer 0 has no URI, but the file has no BIN chunk".into())
            })?),
            None => {
                return Err(self.error(format!(
                    "buffer {b} has no URI (only buffer 0 of a GLB file may)"
                )))
            }
            Some(uri) if uri.starts_with("data:") => Cow::Owned(self.data_uri(b, uri)?),
            Some(uri) => Cow::Owned(
                resolve(uri)
                    .map_err(|e| self.error(format!("buffer {b} ('{}'): {e}", short(uri))))?,
            ),
        };
        let declared = buffer.byte_length;
        if (data.len() as u64) < declared {
            return Err(self.error(format!(
                "buffer {b} declares {declared} bytes, but its data has {}",
                data.len()
            )));
        }
        Ok(match data {
            Cow::Borrowed(d) => Cow::Borrowed(&d[..declared as usize]),
            Cow::Owned(mut d) => {
                d.truncate(declared as usize);
                Cow::Owned(d)
            }
        })
    }

    fn data_uri(&self, b: usize, uri: &str) -> Result<Vec<u8>> {
        let comma = uri.find(',').unwrap_or(uri.len());
        if !uri[..comma].ends_with(";base64") {
            return Err(self.error(format!(
                "buffer {b}: a data URI must be base64 ('data:...;base64,...')"
            )));
        }
        let payload = uri.get(comma + 1..).unwrap_or("");
        super::glb::base64_decode(payload.as_bytes())
            .ok_or_else(|| self.error(format!("buffer {b}: the data URI is not valid base64")))
    }

    /// The values of accessor `index` (`what` names it in errors), `count × kind.width()`
    /// numbers. Floats always; normalized integers only where `normalized_ok`.
    pub fn read(
        &self,
        index: usize,
        what: &str,
        kind: Kind,
        normalized_ok: bool,
    ) -> Result<Vec<f64>> {
        let accessor = self.root.accessors.get(index).ok_or_else(|| {
            self.error(format!(
                "{what}: accessor {index} out of range (the file has {})",
                self.root.accessors.len()
            ))
        })?;
        let fail = |m: String| self.error(format!("{what}: accessor {index} {m}"));
        if accessor.kind != kind.name() {
            return Err(fail(format!(
                "has type {}; expected {}",
                short(&accessor.kind),
                kind.name()
            )));
        }
        let (size, type_name) = component(accessor.component_type).ok_or_else(|| {
            fail(format!(
                "has unknown component type {}",
                accessor.component_type
            ))
        })?;
        let float = accessor.component_type == FLOAT;
        if !(float || normalized_ok && accessor.normalized && size < 4) {
            let expected = if normalized_ok {
                "FLOAT or normalized BYTE/SHORT"
            } else {
                "FLOAT"
            };
            return Err(fail(format!(
                "has component type {type_name}; expected {expected}"
            )));
        }
        if accessor.sparse.is_some() {
            return Err(fail(
                "is sparse; posefield does not read sparse accessors".into(),
            ));
        }
        let values = match accessor.buffer_view {
            None => self.zeros(accessor, kind, &fail)?,
            Some(view) => self.decode(accessor, view, size, kind, &fail)?,
        };
        if values.iter().any(|v| !v.is_finite()) {
            return Err(fail(
                "holds a value that is not finite (NaN or infinity)".into(),
            ));
        }
        Ok(values)
    }

    fn zeros(
        &self,
        accessor: &Accessor,
        kind: Kind,
        fail: &dyn Fn(String) -> Error,
    ) -> Result<Vec<f64>> {
        if accessor.count > self.zero_limit {
            return Err(fail(format!(
                "declares {} elements without data, more than this file can mean",
                accessor.count
            )));
        }
        Ok(vec![0.0; accessor.count as usize * kind.width()])
    }

    /// The bytes of `accessor` through buffer view `view`, bounds checked, decoded.
    fn decode(
        &self,
        accessor: &Accessor,
        view_index: usize,
        size: u64,
        kind: Kind,
        fail: &dyn Fn(String) -> Error,
    ) -> Result<Vec<f64>> {
        let view = self.root.buffer_views.get(view_index).ok_or_else(|| {
            fail(format!(
                "refers to bufferView {view_index}, out of range (the file has {})",
                self.root.buffer_views.len()
            ))
        })?;
        let buffer = self
            .data
            .get(view.buffer)
            .and_then(Option::as_ref)
            .ok_or_else(|| {
                fail(format!(
                "reads bufferView {view_index}, whose buffer {} is out of range (the file has {})",
                view.buffer,
                self.root.buffers.len()
            ))
            })?;
        let view_end = view.byte_offset.checked_add(view.byte_length);
        if view_end.is_none_or(|end| end > buffer.len() as u64) {
            return Err(fail(format!(
                "reads bufferView {view_index}, which reaches past the end of buffer {} ({} bytes)",
                view.buffer,
                buffer.len()
            )));
        }
        let element = size * kind.width() as u64;
        let stride = view.byte_stride.unwrap_or(element);
        if stride < element {
            return Err(fail(format!(
                "has {element}-byte elements, but bufferView {view_index} a byte stride of {stride}"
            )));
        }
        let span = match accessor.count {
            0 => Some(0),
            n => (n - 1)
                .checked_mul(stride)
                .and_then(|s| s.checked_add(element))
                .and_then(|s| s.checked_add(accessor.byte_offset)),
        };
        if span.is_none_or(|s| s > view.byte_length) {
            return Err(fail(format!(
                "reads past the end of its buffer: {} elements from byte {} of bufferView {view_index} ({} bytes)",
                accessor.count, accessor.byte_offset, view.byte_length
            )));
        }
        let start = (view.byte_offset + accessor.byte_offset) as usize;
        let bytes = &buffer[start..];
        let mut out = Vec::with_capacity(accessor.count as usize * kind.width());
        for e in 0..accessor.count as usize {
            let at = e * stride as usize;
            for c in 0..kind.width() {
                out.push(component_value(
                    bytes,
                    at + c * size as usize,
                    accessor.component_type,
                ));
            }
        }
        Ok(out)
    }
}

/// One component as a number; normalized integers mapped to [-1, 1] or [0, 1].
fn component_value(bytes: &[u8], at: usize, kind: u32) -> f64 {
    let b = |i: usize| bytes.get(at + i).copied().unwrap_or(0);
    match kind {
        5120 => (f64::from(b(0) as i8) / 127.0).max(-1.0),
        5121 => f64::from(b(0)) / 255.0,
        5122 => (f64::from(i16::from_le_bytes([b(0), b(1)])) / 32767.0).max(-1.0),
        5123 => f64::from(u16::from_le_bytes([b(0), b(1)])) / 65535.0,
        _ => f64::from(f32::from_le_bytes([b(0), b(1), b(2), b(3)])),
    }
}

/// A string from the file, shortened and made printable for a one-line message.
pub(crate) fn short(text: &str) -> String {
    let clean: String = text
        .chars()
        .take(40)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if text.chars().count() > 40 {
        format!("{clean}...")
    } else {
        clean
    }
}
