//! The `checksum` of a message: FNV-1a 64 over its tensors (name, dtype,
//! shape, bytes) and its other metadata, so a bit flipped anywhere in the
//! content, the layout or the envelope is caught. It guards against
//! corruption, not forgery (that is TLS's job).
//!
//! The byte string hashed is, for each tensor in ascending byte order of
//! name: `name 0x00 dtype 0x00 shape 0x00 data`, where `dtype` is its
//! safetensors name (`F32`, `U8`, ...), `shape` the dimensions in decimal
//! joined by `,` (empty for a scalar) and `data` its little-endian bytes;
//! then, for each metadata entry other than `checksum` in ascending byte
//! order of key: `key 0x00 value 0x00`. The metadata value is the hash as 16
//! lowercase hexadecimal digits.

use std::collections::HashMap;

use safetensors::Dtype;

/// Metadata key of the checksum.
pub const CHECKSUM_KEY: &str = "checksum";

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// FNV-1a 64, fed incrementally.
#[derive(Debug, Clone, Copy)]
struct Fnv1a(u64);

impl Fnv1a {
    fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(FNV_PRIME);
        }
    }
}

/// One tensor as the checksum sees it.
#[derive(Debug, Clone, Copy)]
pub struct ChecksumTensor<'a> {
    /// Tensor name.
    pub name: &'a str,
    /// Stored dtype.
    pub dtype: Dtype,
    /// Shape.
    pub shape: &'a [usize],
    /// Little-endian bytes.
    pub data: &'a [u8],
}

/// The checksum of a message with these tensors and metadata (the
/// `checksum` entry of `metadata`, if any, is left out).
pub fn message_checksum(tensors: &[ChecksumTensor<'_>], metadata: &HashMap<String, String>) -> u64 {
    let mut h = Fnv1a(FNV_OFFSET);
    let mut order: Vec<&ChecksumTensor<'_>> = tensors.iter().collect();
    order.sort_by(|a, b| a.name.cmp(b.name));
    for t in order {
        h.feed(t.name.as_bytes());
        h.feed(&[0]);
        h.feed(t.dtype.to_string().as_bytes());
        h.feed(&[0]);
        let shape: Vec<String> = t.shape.iter().map(usize::to_string).collect();
        h.feed(shape.join(",").as_bytes());
        h.feed(&[0]);
        h.feed(t.data);
    }
    let mut keys: Vec<&String> = metadata.keys().filter(|k| *k != CHECKSUM_KEY).collect();
    keys.sort();
    for key in keys {
        h.feed(key.as_bytes());
        h.feed(&[0]);
        h.feed(metadata[key].as_bytes());
        h.feed(&[0]);
    }
    h.0
}

/// The metadata form of a checksum: 16 lowercase hexadecimal digits.
pub fn checksum_hex(checksum: u64) -> String {
    format!("{checksum:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        let hash = |s: &[u8]| {
            let mut h = Fnv1a(FNV_OFFSET);
            h.feed(s);
            h.0
        };
        assert_eq!(hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn tensor_order_does_not_matter_but_every_part_counts() {
        let meta: HashMap<String, String> = [("kind".to_string(), "x".to_string())].into();
        let a = ChecksumTensor {
            name: "a",
            dtype: Dtype::F32,
            shape: &[1],
            data: &[0, 0, 128, 63],
        };
        let b = ChecksumTensor {
            name: "b",
            dtype: Dtype::U8,
            shape: &[],
            data: &[1],
        };
        let base = message_checksum(&[a, b], &meta);
        assert_eq!(base, message_checksum(&[b, a], &meta));
        let mut with_sum = meta.clone();
        with_sum.insert(CHECKSUM_KEY.into(), "anything".into());
        assert_eq!(base, message_checksum(&[a, b], &with_sum));
        let variants = [
            message_checksum(&[ChecksumTensor { name: "c", ..a }, b], &meta),
            message_checksum(
                &[
                    ChecksumTensor {
                        dtype: Dtype::I32,
                        ..a
                    },
                    b,
                ],
                &meta,
            ),
            message_checksum(
                &[
                    ChecksumTensor {
                        shape: &[1, 1],
                        ..a
                    },
                    b,
                ],
                &meta,
            ),
            message_checksum(
                &[
                    ChecksumTensor {
                        data: &[0, 0, 128, 64],
                        ..a
                    },
                    b,
                ],
                &meta,
            ),
            message_checksum(&[a, b], &HashMap::new()),
        ];
        for v in variants {
            assert_ne!(v, base);
        }
    }

    #[test]
    fn hex_is_sixteen_lowercase_digits() {
        assert_eq!(checksum_hex(0xAB), "00000000000000ab");
        assert_eq!(checksum_hex(u64::MAX).len(), 16);
    }
}
