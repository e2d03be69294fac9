//! The MAVLink 2 signing key (<https://mavlink.io/en/guide/message_signing.html>): a key file
//! holds either the 32-byte key as 64 hex digits, or a passphrase whose SHA-256 is the key
//! (what MAVProxy's `signing setup <passphrase>` and QGroundControl use).
use super::config::ServiceError;
use mavlink::{SigningConfig, SigningData};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The 32-byte key from the text of a key file.
pub fn key_from_text(text: &str) -> Option<[u8; 32]> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    if t.len() == 64 && t.bytes().all(|b| b.is_ascii_hexdigit()) {
        let mut k = [0u8; 32];
        for (i, k) in k.iter_mut().enumerate() {
            *k = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).ok()?;
        }
        return Some(k);
    }
    Some(Sha256::digest(t.as_bytes()).into())
}

/// Reads a key file.
///
/// # Errors
/// [`ServiceError::Key`] if unreadable or empty.
pub fn load_key(file: &Path) -> Result<[u8; 32], ServiceError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| ServiceError::Key { file: file.to_path_buf(), reason: e.to_string() })?;
    key_from_text(&text)
        .ok_or_else(|| ServiceError::Key { file: file.to_path_buf(), reason: "the file is empty".into() })
}

/// Signing state for a link: signs outgoing frames and verifies incoming signatures. Unsigned
/// frames are let through the codec (marked `Unsigned`) so the service can refuse them with a
/// reason instead of dropping them silently.
pub fn signing_data(key: [u8; 32], link_id: u8) -> SigningData {
    SigningData::from_config(SigningConfig::new(key, link_id, true, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hex_key_is_taken_as_is_and_a_passphrase_is_hashed() {
        let hex = "00".repeat(31) + "ff";
        assert_eq!(key_from_text(&hex).unwrap()[31], 0xff);
        let k = key_from_text("secret\n").unwrap();
        assert_eq!(k, <[u8; 32]>::from(Sha256::digest(b"secret")));
        assert_eq!(key_from_text("  \n"), None);
    }
}
