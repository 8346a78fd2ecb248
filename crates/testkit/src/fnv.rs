//! FNV-1a, 64 bit: the checksum that ends a serialized FMU state (the FMU computes it in
//! `src/instance/serial.rs`; this is the tests' own copy, so that a change there shows).

/// FNV-1a 64 of `data`.
pub fn fnv1a(data: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// `bytes` with its last 8 bytes replaced by the checksum of the rest (so that a crafted or
/// mutated state gets past the checksum to the checks behind it). Shorter inputs are returned
/// as they are.
pub fn with_checksum(mut bytes: Vec<u8>) -> Vec<u8> {
    if let Some(n) = bytes.len().checked_sub(8) {
        let sum = fnv1a(&bytes[..n]);
        bytes[n..].copy_from_slice(&sum.to_le_bytes());
    }
    bytes
}

#[cfg(test)]
mod tests {
    #[test]
    fn known_values() {
        // the offset basis, and FNV-1a 64 of "a"
        assert_eq!(super::fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(super::fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
