//! Writes one safetensors buffer, the same bytes for the same tensors and
//! metadata (`safetensors::serialize` takes the metadata as a `HashMap` and
//! writes it in that map's random order, so two encodings of one message
//! differed).
//!
//! The bytes are those `safetensors::serialize` writes, with the metadata
//! keys sorted: the header length as a little-endian `u64`; the JSON header
//! without whitespace, `{"__metadata__":{"<key>":"<value>",...}` (keys in
//! ascending byte order) then `"<name>":{"dtype":"F32","shape":[..],
//! "data_offsets":[start,end]}` for each tensor, padded with spaces to a
//! multiple of 8 bytes; then the tensors' data back to back. Tensors are in
//! descending dtype order of safetensors' `Dtype` (wider dtypes first, so
//! each tensor's data stays aligned to its element size when the buffer
//! is), then ascending name; strings are escaped as `serde_json` does.

use std::collections::HashMap;
use std::fmt::Write as _;

use safetensors::Dtype;

use crate::checksum::ChecksumTensor;
use crate::excerpt::excerpt;
use crate::wire_error::WireError;

/// The safetensors buffer of `tensors` (as the checksum sees them: name,
/// dtype, shape, little-endian data) and `metadata`.
///
/// # Errors
///
/// [`WireError::Encode`] if a tensor's data is not as long as its dtype
/// and shape say, or its size overflows.
pub fn write_buffer(
    tensors: &[ChecksumTensor<'_>],
    metadata: &HashMap<String, String>,
) -> Result<Vec<u8>, WireError> {
    let mut order: Vec<&ChecksumTensor<'_>> = tensors.iter().collect();
    order.sort_by(|a, b| b.dtype.cmp(&a.dtype).then(a.name.cmp(b.name)));

    let mut header = String::from("{");
    if !metadata.is_empty() {
        let mut keys: Vec<&String> = metadata.keys().collect();
        keys.sort();
        header.push_str("\"__metadata__\":{");
        for (i, key) in keys.into_iter().enumerate() {
            if i > 0 {
                header.push(',');
            }
            json_string(&mut header, key);
            header.push(':');
            json_string(&mut header, &metadata[key]);
        }
        header.push('}');
    }
    let mut offset = 0usize;
    for (i, t) in order.iter().enumerate() {
        let size = data_len(t.dtype, t.shape).ok_or_else(|| WireError::Encode {
            reason: format!("the size of tensor `{}` overflows", excerpt(t.name)),
        })?;
        if size != t.data.len() {
            return Err(WireError::Encode {
                reason: format!(
                    "tensor `{}` has {} bytes of data, its dtype and shape need {size}",
                    excerpt(t.name),
                    t.data.len()
                ),
            });
        }
        if i > 0 || !metadata.is_empty() {
            header.push(',');
        }
        json_string(&mut header, t.name);
        let shape: Vec<String> = t.shape.iter().map(usize::to_string).collect();
        let end = offset + size; // at most the sum of the data lengths
        let _ = write!(
            header,
            ":{{\"dtype\":\"{}\",\"shape\":[{}],\"data_offsets\":[{offset},{end}]}}",
            t.dtype,
            shape.join(",")
        );
        offset = end;
    }
    header.push('}');
    let mut header = header.into_bytes();
    header.resize(header.len().next_multiple_of(8), b' ');

    let mut out = Vec::with_capacity(8 + header.len() + offset);
    out.extend((header.len() as u64).to_le_bytes());
    out.extend(header);
    for t in order {
        out.extend_from_slice(t.data);
    }
    Ok(out)
}

/// Bytes of a tensor of `dtype` and `shape`, if it does not overflow and
/// is whole bytes.
fn data_len(dtype: Dtype, shape: &[usize]) -> Option<usize> {
    let elements = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d))?;
    let bits = elements.checked_mul(dtype.bitsize())?;
    bits.is_multiple_of(8).then_some(bits / 8)
}

/// `text` as a JSON string, escaped as `serde_json` escapes it.
fn json_string(out: &mut String, text: &str) {
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            c if u32::from(c) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use safetensors::tensor::{SafeTensors, TensorView};

    use super::*;

    type Tensor = (String, Dtype, Vec<usize>, Vec<u8>);

    fn sample() -> (Vec<Tensor>, HashMap<String, String>) {
        let tensors = vec![
            ("b".to_string(), Dtype::U8, vec![3], vec![1, 2, 3]),
            (
                "a".to_string(),
                Dtype::F32,
                vec![2, 1],
                vec![0, 0, 128, 63, 0, 0, 0, 64],
            ),
            ("c\"\n\u{1}é".to_string(), Dtype::U64, vec![], vec![7; 8]),
            ("e".to_string(), Dtype::U8, vec![0, 2], vec![]),
        ];
        let metadata = [("k\\ey".to_string(), "v\t\"1\"".to_string())].into();
        (tensors, metadata)
    }

    fn views(tensors: &[Tensor]) -> Vec<ChecksumTensor<'_>> {
        tensors
            .iter()
            .map(|(name, dtype, shape, data)| ChecksumTensor {
                name,
                dtype: *dtype,
                shape,
                data,
            })
            .collect()
    }

    #[test]
    fn the_bytes_are_those_of_safetensors_serialize() {
        let (tensors, metadata) = sample();
        let ours = write_buffer(&views(&tensors), &metadata).unwrap();
        let theirs = safetensors::serialize(
            tensors
                .iter()
                .map(|(n, d, s, data)| (n.clone(), TensorView::new(*d, s.clone(), data).unwrap())),
            Some(metadata),
        )
        .unwrap();
        assert_eq!(ours, theirs);
        let no_metadata = write_buffer(&views(&tensors), &HashMap::new()).unwrap();
        let theirs = safetensors::serialize(
            tensors
                .iter()
                .map(|(n, d, s, data)| (n.clone(), TensorView::new(*d, s.clone(), data).unwrap())),
            None,
        )
        .unwrap();
        assert_eq!(no_metadata, theirs);
    }

    #[test]
    fn metadata_keys_are_sorted_so_the_bytes_are_deterministic() {
        let (tensors, _) = sample();
        let metadata: HashMap<String, String> = (0..20)
            .map(|i| (format!("key{i}"), format!("{i}")))
            .collect();
        let bytes = write_buffer(&views(&tensors), &metadata).unwrap();
        let again: HashMap<String, String> = metadata.clone().into_iter().collect();
        assert_eq!(write_buffer(&views(&tensors), &again).unwrap(), bytes);
        let (n, header) = SafeTensors::read_metadata(&bytes).unwrap();
        assert_eq!(header.metadata().as_ref(), Some(&metadata));
        let text = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
        assert!(text.starts_with(r#"{"__metadata__":{"key0":"0","key1":"1","key10":"10""#));
        assert_eq!((8 + n) % 8, 0);
    }

    #[test]
    fn data_of_the_wrong_length_is_refused() {
        let (mut tensors, metadata) = sample();
        tensors[0].3.push(0);
        assert!(matches!(
            write_buffer(&views(&tensors), &metadata),
            Err(WireError::Encode { .. })
        ));
        let huge = [usize::MAX, 2];
        let t = ChecksumTensor {
            name: "x",
            dtype: Dtype::U8,
            shape: &huge,
            data: &[],
        };
        assert!(write_buffer(&[t], &metadata).is_err());
    }
}
