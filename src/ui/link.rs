//! The scenario in a URL: its TOML text percent-encoded for the page's hash.

/// Encodes a scenario for a URL fragment (percent-encoding of the TOML text).
pub fn encode_scenario(toml: &str) -> String {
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

/// Decodes [`encode_scenario`]; None when malformed.
pub fn decode_scenario(s: &str) -> Option<String> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_url_encoding_round_trips() {
        let text = crate::core::model::shipped::SHIPPED[0].1;
        assert_eq!(
            decode_scenario(&encode_scenario(text)).as_deref(),
            Some(text)
        );
    }
}
