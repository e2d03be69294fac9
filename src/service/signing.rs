//! The MAVLink 2 signing key (<https://mavlink.io/en/guide/message_signing.html>): a key file
//! holds either the 32-byte key as 64 hex digits, or a passphrase whose SHA-256 is the key
//! (what MAVProxy's `signing setup <passphrase>` and QGroundControl use).
use super::config::ServiceError;
use mavlink::{SigningConfig, SigningData};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The shortest passphrase a key file may hold: a shorter one is guessed in moments.
pub const MIN_PASSPHRASE: usize = 8;

/// Why the text of a key file gives no key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeyText {
    /// Nothing but white space.
    Empty,
    /// A passphrase shorter than [`MIN_PASSPHRASE`] characters.
    Short(usize),
    /// Only hex digits, as a key would be, but not 64 of them (a cut or mistyped key, which
    /// would otherwise be hashed as a passphrase into another key without a word).
    HexLength(usize),
}

impl std::fmt::Display for KeyText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KeyText::Empty => write!(f, "the file is empty"),
            KeyText::Short(n) => write!(f, "a passphrase of {n} characters; at least {MIN_PASSPHRASE} are needed"),
            KeyText::HexLength(n) => write!(f, "{n} hex digits: a key is 64 (32 bytes)"),
        }
    }
}

/// The 32-byte key from the text of a key file: 64 hex digits are the key, any other text of
/// at least [`MIN_PASSPHRASE`] characters is a passphrase whose SHA-256 is the key.
///
/// # Errors
/// [`KeyText`]: empty, too short, or hex digits of the wrong count.
pub fn key_from_text(text: &str) -> Result<[u8; 32], KeyText> {
    let t = text.trim();
    if t.is_empty() {
        return Err(KeyText::Empty);
    }
    let hex = t.bytes().all(|b| b.is_ascii_hexdigit());
    if hex && t.len() == 64 {
        let mut k = [0u8; 32];
        for (i, k) in k.iter_mut().enumerate() {
            *k = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|_| KeyText::HexLength(t.len()))?;
        }
        return Ok(k);
    }
    if hex && t.len() >= 16 {
        return Err(KeyText::HexLength(t.len()));
    }
    let n = t.chars().count();
    if n < MIN_PASSPHRASE {
        return Err(KeyText::Short(n));
    }
    Ok(Sha256::digest(t.as_bytes()).into())
}

/// Reads a key file.
///
/// # Errors
/// [`ServiceError::Key`], naming the file: missing, unreadable (not UTF-8, a directory, no
/// permission), empty, a short passphrase or a cut hex key.
pub fn load_key(file: &Path) -> Result<[u8; 32], ServiceError> {
    let err = |reason: String| ServiceError::Key { file: file.to_path_buf(), reason };
    let text = std::fs::read_to_string(file).map_err(|e| err(e.to_string()))?;
    key_from_text(&text).map_err(|e| err(e.to_string()))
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
        let k = key_from_text("secret passphrase\n").unwrap();
        assert_eq!(k, <[u8; 32]>::from(Sha256::digest(b"secret passphrase")));
    }

    #[test]
    fn an_empty_file_a_short_passphrase_or_a_cut_hex_key_gives_no_key() {
        assert_eq!(key_from_text("  \n"), Err(KeyText::Empty));
        assert_eq!(key_from_text("secret"), Err(KeyText::Short(6)));
        assert_eq!(key_from_text(&"ab".repeat(16)), Err(KeyText::HexLength(32)));
        assert_eq!(key_from_text(&"ab".repeat(33)), Err(KeyText::HexLength(66)));
        // Eight characters are enough; short hex-looking words are passphrases.
        assert!(key_from_text("deadbeef").is_ok() && key_from_text("12345678").is_ok());
    }
}
