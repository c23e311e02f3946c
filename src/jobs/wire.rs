//! The wire format of workers' answers: a head as JSON (its length first, u64 LE), then
//! maps as little-endian f64s (a typed array on the web, transferred, not copied). Curves
//! and reports travel in the head (JSON floats round-trip exactly); each job's file says
//! what its head and maps are.

use serde::Serialize;

use super::request::RemoteError;

/// An answer's bytes: the head as JSON (its length first, u64 LE), then each map's values
/// as f64 LE.
pub fn frame<H: Serialize>(head: &H, maps: &[&[f64]]) -> Vec<u8> {
    let json = serde_json::to_vec(head).unwrap_or_default();
    let values: usize = maps.iter().map(|m| m.len()).sum();
    let mut out = Vec::with_capacity(8 + json.len() + 8 * values);
    out.extend((json.len() as u64).to_le_bytes());
    out.extend(json);
    for m in maps {
        out.extend(m.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}

/// The head and the `count` maps of `len` values each of an answer [`frame`] wrote (each map
/// read `per_call` values per call, which V8 optimises sooner than one loop over a whole map);
/// an answer of another shape is malformed.
pub fn unframe<H: serde::de::DeserializeOwned>(
    bytes: &[u8],
    count: usize,
    len: usize,
    per_call: usize,
) -> Result<(H, Vec<Vec<f64>>), RemoteError> {
    let malformed = |what: &str| RemoteError::Malformed(what.to_string());
    let (head_len, rest) = bytes
        .split_at_checked(8)
        .ok_or_else(|| malformed("no header"))?;
    let head_len = u64::from_le_bytes(head_len.try_into().expect("8 bytes")) as usize;
    let (json, maps) = rest
        .split_at_checked(head_len)
        .ok_or_else(|| malformed("a short head"))?;
    let head = serde_json::from_slice(json).map_err(|e| RemoteError::Malformed(e.to_string()))?;
    if maps.len() != count * len * 8 {
        return Err(malformed("the maps have the wrong size"));
    }
    let maps = maps
        .chunks_exact((len * 8).max(1))
        .map(|b| f64s(b, per_call))
        .collect::<Vec<_>>();
    if maps.len() != count {
        return Err(malformed("a map is missing"));
    }
    Ok((head, maps))
}

/// f64s from little-endian bytes (a whole number of them), read `per_call` at a time:
/// V8 optimises a wasm function once it has been called often, so one call per row is
/// several times faster in the browser than one loop over a whole map.
fn f64s(bytes: &[u8], per_call: usize) -> Vec<f64> {
    #[inline(never)]
    fn read(bytes: &[u8], out: &mut Vec<f64>) {
        out.extend(
            bytes
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8"))),
        );
    }
    let mut out = Vec::with_capacity(bytes.len() / 8);
    for chunk in bytes.chunks((per_call * 8).max(8)) {
        read(chunk, &mut out);
    }
    out
}
