//! FNV-1a 64: the model text's hash in run.json and the checkpoint's checksum.

/// FNV-1a 64 of `bytes`, in hex (run.json's model hash).
pub fn fnv1a64(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64_bits(bytes))
}

/// FNV-1a 64 of `bytes` (also the checkpoint's checksum).
pub fn fnv1a64_bits(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
