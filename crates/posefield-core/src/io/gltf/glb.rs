//! The binary glTF container: a 12-byte header, a JSON chunk, an optional BIN chunk, each
//! chunk 4-byte aligned (JSON padded with spaces, BIN with zeros).

use crate::error::{Error, Result};

const MAGIC: &[u8; 4] = b"glTF";
const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;
const HEADER: usize = 12;
const CHUNK_HEADER: usize = 8;

/// A whole GLB file from its JSON text and binary buffer.
pub(crate) fn pack(json: &[u8], bin: &[u8]) -> Result<Vec<u8>> {
    let json_len = json.len().next_multiple_of(4);
    let bin_len = bin.len().next_multiple_of(4);
    let mut total = HEADER + CHUNK_HEADER + json_len;
    if !bin.is_empty() {
        total += CHUNK_HEADER + bin_len;
    }
    let total32 = u32::try_from(total).map_err(|_| {
        Error::invalid(format!("a {total}-byte GLB file is over the format's 4 GB"))
    })?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    // Both lengths fit: each is below the total checked above.
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(&JSON.to_le_bytes());
    out.extend_from_slice(json);
    out.resize(HEADER + CHUNK_HEADER + json_len, b' ');
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(&BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    Ok(out)
}

/// True when `bytes` start like a GLB file (rather than glTF JSON).
pub(crate) fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at + 4)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON chunk and the BIN chunk (if any) of a GLB file.
pub(crate) fn unpack<'a>(bytes: &'a [u8], file: &str) -> Result<(&'a [u8], Option<&'a [u8]>)> {
    let fail = |m: String| Error::gltf(file, m);
    if bytes.len() < HEADER {
        return Err(fail(format!(
            "truncated: {} bytes, but a GLB file starts with a 12-byte header",
            bytes.len()
        )));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(fail(format!(
            "GLB version {version}; posefield reads glTF 2.0 (version 2)"
        )));
    }
    let declared = u32_at(bytes, 8).unwrap_or(0) as usize;
    if declared > bytes.len() {
        return Err(fail(format!(
            "truncated: the GLB header declares {declared} bytes, the file has {}",
            bytes.len()
        )));
    }
    if declared < bytes.len() {
        return Err(fail(format!(
            "the GLB header declares {declared} bytes, but the file has {}",
            bytes.len()
        )));
    }
    let (json, next) = chunk(bytes, HEADER, "JSON", file)?;
    if json.0 != JSON {
        return Err(fail(format!(
            "the first GLB chunk is of type 0x{:08X}; expected JSON (0x{JSON:08X})",
            json.0
        )));
    }
    let mut bin = None;
    let mut at = next;
    // Chunks of unknown types are skipped, as the specification asks.
    while at < bytes.len() {
        let (found, after) = chunk(bytes, at, "BIN", file)?;
        if found.0 == BIN && bin.is_none() {
            bin = Some(found.1);
        }
        at = after;
    }
    Ok((json.1, bin))
}

/// The JSON chunk of a GLB file's start (header and first chunk; the rest may be missing), as
/// glTF JSON text: for reading the JSON without the buffers.
pub(crate) fn first_chunk<'a>(bytes: &'a [u8], file: &str) -> Result<&'a [u8]> {
    let ((kind, json), _) = chunk(bytes, HEADER, "JSON", file)?;
    if kind != JSON {
        return Err(Error::gltf(file, "the first GLB chunk is not JSON"));
    }
    Ok(json)
}

/// The chunk at `at`: its type and data, and where the next one starts.
fn chunk<'a>(
    bytes: &'a [u8],
    at: usize,
    what: &str,
    file: &str,
) -> Result<((u32, &'a [u8]), usize)> {
    let (Some(length), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
        return Err(Error::gltf(
            file,
            format!(
                "truncated: the {what} chunk header at byte {at} needs 8 bytes, the file has {} after it",
                bytes.len() - at
            ),
        ));
    };
    let start = at + CHUNK_HEADER;
    let end = start
        .checked_add(length as usize)
        .filter(|&e| e <= bytes.len());
    let Some(end) = end else {
        let name = match kind {
            JSON => "JSON chunk",
            BIN => "BIN chunk",
            _ => "chunk",
        };
        return Err(Error::gltf(
            file,
            format!(
                "wrong chunk length: the {name} at byte {at} declares {length} bytes, \
                 but only {} follow",
                bytes.len() - start
            ),
        ));
    };
    Ok(((kind, &bytes[start..end]), end))
}

/// Decodes standard base64 (padding optional); `None` on a character outside the alphabet.
pub(crate) fn base64_decode(text: &[u8]) -> Option<Vec<u8>> {
    let text = text
        .strip_suffix(b"==")
        .or_else(|| text.strip_suffix(b"="))
        .unwrap_or(text);
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0;
    for &c in text {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_then_unpack() {
        let glb = pack(br#"{"a":1}"#, &[1, 2, 3, 4, 5]).unwrap();
        assert_eq!(glb.len() % 4, 0);
        let (json, bin) = unpack(&glb, "t.glb").unwrap();
        assert_eq!(json, br#"{"a":1} "#);
        assert_eq!(bin.unwrap(), &[1, 2, 3, 4, 5, 0, 0, 0]);
    }

    #[test]
    fn base64() {
        assert_eq!(base64_decode(b"aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode(b"aGVsbG8h").unwrap(), b"hello!");
        assert_eq!(base64_decode(b"").unwrap(), b"");
        assert!(base64_decode(b"a?b").is_none());
    }
}
