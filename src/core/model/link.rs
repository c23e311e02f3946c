//! The scenario in a URL: its TOML text compressed (zlib: deflate with a checksum) and
//! base64url-encoded behind the version marker [`COMPRESSED`]. Links of the first format, the
//! TOML text percent-encoded, still open.

/// What a compressed link's value starts with. A percent-encoded TOML text never does: `:`
/// is always encoded there, and no TOML document starts with `z1:`.
pub const COMPRESSED: &str = "z1:";

/// The most a link may inflate to (bytes): far above any scenario, well below a tab's memory.
const MAX_INFLATED: usize = 1 << 20;

/// Encodes a scenario for a URL fragment: [`COMPRESSED`] and the TOML text compressed,
/// base64url without padding.
pub fn encode_scenario(toml: &str) -> String {
    let packed = miniz_oxide::deflate::compress_to_vec_zlib(toml.as_bytes(), 10);
    format!("{COMPRESSED}{}", base64url_encode(&packed))
}

/// Encodes a scenario the first way: the TOML text percent-encoded (the links shared before
/// [`COMPRESSED`]; kept to test that they still open).
pub fn encode_scenario_percent(toml: &str) -> String {
    let mut out = String::with_capacity(toml.len() * 2);
    for b in toml.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The scenario text a link's value carries: either format. A compressed link that does not
/// decode (a character lost in copying) is handed on as it is, so that the page opens with
/// the broken-link error ([`damaged`] says what is wrong) rather than without the link;
/// None for a percent-encoded value that is malformed.
pub fn decode_scenario(s: &str) -> Option<String> {
    if s.starts_with(COMPRESSED) {
        return Some(decode_compressed(s).unwrap_or_else(|_| s.to_string()));
    }
    decode_percent(s)
}

/// Why a link's text (what [`decode_scenario`] gave) is a damaged compressed link, if it is.
pub fn damaged(text: &str) -> Option<String> {
    text.starts_with(COMPRESSED)
        .then(|| decode_compressed(text).err())
        .flatten()
}

/// A compressed link's text.
fn decode_compressed(s: &str) -> Result<String, String> {
    let body = s.strip_prefix(COMPRESSED).unwrap_or(s);
    let packed = base64url_decode(body)
        .ok_or("the link is damaged: it has characters a link of this app never has")?;
    let bytes = miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(&packed, MAX_INFLATED)
        .map_err(|e| {
            format!(
                "the link is damaged: it does not decompress ({:?})",
                e.status
            )
        })?;
    String::from_utf8(bytes).map_err(|_| "the link is damaged: it is not text".to_string())
}

/// A percent-encoded link's text (`+` read as a space); None when malformed.
fn decode_percent(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(if bytes[i] == b'+' { b' ' } else { bytes[i] });
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

/// base64url (RFC 4648 §5) without padding.
fn base64url_encode(data: &[u8]) -> String {
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let v = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..=chunk.len() {
            out.push(ALPHABET[((v >> (18 - 6 * k)) & 63) as usize] as char);
        }
    }
    out
}

/// Decodes [`base64url_encode`] (padding tolerated); None on a character outside the
/// alphabet or a length no encoding has.
fn base64url_decode(s: &str) -> Option<Vec<u8>> {
    let s = s.trim_end_matches('=');
    if s.len() % 4 == 1 {
        return None;
    }
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    for chunk in s.as_bytes().chunks(4) {
        let mut v = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            let d = ALPHABET.iter().position(|&a| a == c)? as u32;
            v |= d << (18 - 6 * k);
        }
        for k in 0..chunk.len() - 1 {
            out.push((v >> (16 - 8 * k)) as u8);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_url_encoding_round_trips() {
        for (_, text) in crate::core::model::shipped::SHIPPED {
            let link = encode_scenario(text);
            assert!(link.starts_with(COMPRESSED));
            assert_eq!(decode_scenario(&link).as_deref(), Some(*text));
            assert_eq!(damaged(text), None);
        }
    }

    #[test]
    fn a_link_of_the_percent_format_decodes_to_the_same_toml() {
        let text = crate::core::model::shipped::SHIPPED[0].1;
        let old = encode_scenario_percent(text);
        assert!(!old.starts_with(COMPRESSED));
        assert_eq!(decode_scenario(&old).as_deref(), Some(text));
        // As a browser's encodeURIComponent writes it, and with `+` for spaces.
        assert_eq!(
            decode_scenario("states%20%3D%20%5B%22x%22%5D").as_deref(),
            Some("states = [\"x\"]")
        );
        assert_eq!(decode_scenario("a+b").as_deref(), Some("a b"));
        assert_eq!(decode_scenario("%4"), None);
    }

    #[test]
    fn compressed_links_of_the_shipped_scenarios_are_shorter() {
        for (stem, text) in crate::core::model::shipped::SHIPPED {
            let (new, old) = (
                encode_scenario(text).len(),
                encode_scenario_percent(text).len(),
            );
            println!(
                "{stem}: {new} characters, {old} percent-encoded, ratio {:.2}",
                new as f64 / old as f64
            );
            assert!(new < old, "{stem}: {new} ≥ {old}");
        }
    }

    #[test]
    fn a_damaged_compressed_link_is_handed_on_and_says_so() {
        let link = encode_scenario(crate::core::model::shipped::SHIPPED[0].1);
        let mut chars: Vec<char> = link.chars().collect();
        let k = chars.len() / 2;
        chars[k] = if chars[k] == 'A' { 'B' } else { 'A' };
        let flipped: String = chars.into_iter().collect();
        for bad in [
            flipped,
            link[..link.len() - 5].to_string(),
            format!("{link}!"),
            COMPRESSED.to_string() + "x",
        ] {
            let text = decode_scenario(&bad).expect("handed on");
            let why = damaged(&text).unwrap_or_else(|| panic!("{bad}: not seen as damaged"));
            assert!(why.contains("damaged"), "{why}");
        }
    }

    #[test]
    fn base64url_round_trips_every_length() {
        let data: Vec<u8> = (0..=255u8).collect();
        for n in 0..40 {
            let enc = base64url_encode(&data[..n]);
            assert!(enc.bytes().all(|c| ALPHABET.contains(&c)));
            assert_eq!(base64url_decode(&enc).as_deref(), Some(&data[..n]), "{n}");
        }
        assert_eq!(base64url_encode(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64url_encode(b"\xfb\xff"), "-_8");
    }
}
