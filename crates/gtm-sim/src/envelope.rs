//! The envelope of gtm's binary files (simulation checkpoints, test checkpoints, the specimen
//! cache): an 8-byte magic that names the kind and version of the content, the payload length
//! and an FNV-1a 64-bit checksum of the payload, all little-endian, then the payload (bincode
//! with fixed-width integers).
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic, e.g. `GTMSIM01` |
//! | 8..16 | payload length `n` (u64) |
//! | 16..24 | FNV-1a 64 of the payload (u64) |
//! | 24..24+n | payload |
//!
//! A truncated, damaged or foreign file is therefore refused with an error that says which,
//! before any of it is decoded; and decoding is bounded by the payload length, so that a
//! length prefix inside the payload cannot make the reader allocate more than the file holds.

use bincode::Options;
use gtm_core::{GtmError, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Bytes in front of the payload.
pub const HEADER_LEN: usize = 24;

/// FNV-1a 64-bit hash of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The bincode configuration of every payload: fixed-width little-endian integers (the layout of
/// `bincode::serialize`), no trailing bytes.
fn options() -> impl Options {
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .reject_trailing_bytes()
}

/// Serialise `value` and wrap it in the envelope with `magic`. `what` names the content in the
/// error.
///
/// # Errors
/// [`GtmError::Io`] naming `what` if the value cannot be serialised.
pub fn encode<T: Serialize + ?Sized>(magic: &[u8; 8], value: &T, what: &str) -> Result<Vec<u8>> {
    let payload = options().serialize(value).map_err(|e| GtmError::Io {
        path: what.to_string(),
        message: format!("cannot encode: {e}"),
    })?;
    Ok(seal(magic, &payload))
}

/// Wrap `payload` in the envelope with `magic`.
pub fn seal(magic: &[u8; 8], payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fn damaged(what: &str, message: String) -> GtmError {
    GtmError::Parse {
        file: what.to_string(),
        line: 0,
        message,
    }
}

/// The payload of `bytes` after checking the magic, the length and the checksum. `what` names
/// the file in errors.
///
/// # Errors
/// [`GtmError::Parse`] naming `what` and saying what is wrong: not this kind of file (or
/// another version), truncated (with the lengths), or damaged (checksum mismatch).
pub fn open<'a>(magic: &[u8; 8], bytes: &'a [u8], what: &str) -> Result<&'a [u8]> {
    let kind = String::from_utf8_lossy(magic);
    if bytes.len() < 8 || &bytes[..8] != magic {
        return Err(damaged(
            what,
            format!(
                "not a {kind} file (it does not start with `{kind}`): another kind of file, or \
                 one written by another version of gtm"
            ),
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(damaged(
            what,
            format!(
                "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
                bytes.len()
            ),
        ));
    }
    let word = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[k..k + 8]);
        u64::from_le_bytes(b)
    };
    let (len, sum) = (word(8), word(16));
    let have = (bytes.len() - HEADER_LEN) as u64;
    if len != have {
        return Err(damaged(
            what,
            format!(
                "truncated or damaged: the header announces {len} bytes of content, the file \
                 holds {have}"
            ),
        ));
    }
    let payload = &bytes[HEADER_LEN..];
    let actual = fnv1a64(payload);
    if actual != sum {
        return Err(damaged(
            what,
            format!(
                "damaged: checksum {actual:016x} of the content differs from the recorded \
                 {sum:016x}"
            ),
        ));
    }
    Ok(payload)
}

/// Decode a payload with at most its own length of allocations from length prefixes.
///
/// # Errors
/// [`GtmError::Parse`] naming `what` with bincode's reason.
pub fn decode_payload<T: DeserializeOwned>(payload: &[u8], what: &str) -> Result<T> {
    options()
        .with_limit(payload.len() as u64)
        .deserialize(payload)
        .map_err(|e| damaged(what, format!("cannot decode the content: {e}")))
}

/// [`open`] then [`decode_payload`].
///
/// # Errors
/// Those of both.
pub fn decode<T: DeserializeOwned>(magic: &[u8; 8], bytes: &[u8], what: &str) -> Result<T> {
    decode_payload(open(magic, bytes, what)?, what)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAGIC: &[u8; 8] = b"GTMTEST1";

    fn msg(e: GtmError) -> String {
        assert!(matches!(e, GtmError::Parse { .. }), "{e:?}");
        e.to_string()
    }

    #[test]
    fn round_trip_and_layout() {
        let v = (vec![1.5f64, -2.0], "abc".to_string(), 7u32);
        let bytes = encode(MAGIC, &v, "t.bin").unwrap();
        assert_eq!(&bytes[..8], MAGIC);
        // The payload is what bincode::serialize writes.
        assert_eq!(&bytes[HEADER_LEN..], &bincode::serialize(&v).unwrap()[..]);
        let back: (Vec<f64>, String, u32) = decode(MAGIC, &bytes, "t.bin").unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn foreign_truncated_and_damaged_files_are_refused_by_name() {
        let bytes = encode(MAGIC, &vec![3.0f64; 10], "t.bin").unwrap();
        let e = msg(decode::<Vec<f64>>(b"GTMOTHER", &bytes, "t.bin").unwrap_err());
        assert!(e.contains("t.bin") && e.contains("GTMOTHER"), "{e}");
        let e = msg(decode::<Vec<f64>>(MAGIC, &bytes[..12], "t.bin").unwrap_err());
        assert!(e.contains("truncated"), "{e}");
        let e = msg(decode::<Vec<f64>>(MAGIC, &bytes[..bytes.len() - 1], "t.bin").unwrap_err());
        assert!(e.contains("truncated") && e.contains("announces"), "{e}");
        let mut flipped = bytes.clone();
        flipped[HEADER_LEN + 20] ^= 0x10;
        let e = msg(decode::<Vec<f64>>(MAGIC, &flipped, "t.bin").unwrap_err());
        assert!(e.contains("checksum"), "{e}");
        let e = msg(decode::<Vec<f64>>(MAGIC, b"", "t.bin").unwrap_err());
        assert!(e.contains("not a GTMTEST1 file"), "{e}");
    }

    #[test]
    fn a_huge_length_prefix_is_an_error_not_an_allocation() {
        // A vector that claims 2^60 elements, sealed with a valid checksum.
        let mut payload = (1u64 << 60).to_le_bytes().to_vec();
        payload.extend_from_slice(&[0u8; 16]);
        let bytes = seal(MAGIC, &payload);
        let e = msg(decode::<Vec<f64>>(MAGIC, &bytes, "t.bin").unwrap_err());
        assert!(e.contains("cannot decode"), "{e}");
        let e = msg(decode::<String>(MAGIC, &bytes, "t.bin").unwrap_err());
        assert!(e.contains("cannot decode"), "{e}");
        // Trailing bytes are refused too.
        let bytes = seal(MAGIC, &[1, 0, 0, 0, 9]);
        assert!(decode::<u32>(MAGIC, &bytes, "t.bin").is_err());
    }
}
