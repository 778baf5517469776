//! A scan of a buffer's JSON header, before safetensors parses it: every
//! integer outside a string must be at most the length of the buffer.
//!
//! safetensors 0.8 (`SafeTensors::read_metadata`) adds the end of the last
//! tensor's data to the header length without checking for overflow, so a
//! header whose data offsets sum to nearly `2^64` makes it panic when
//! overflow checks are on (debug builds, `cargo test`) and wrap otherwise.
//! The only integers outside strings in a header are shape dimensions and
//! data offsets, and in a valid message neither exceeds the buffer length
//! (a free dimension counts elements of at least one byte each; the fixed
//! ones are at most 8), so refusing larger ones refuses nothing valid and
//! keeps every offset far from overflow. Metadata values are strings and
//! are not scanned.

use crate::excerpt::excerpt;
use crate::wire_error::WireError;

/// Checks that every integer literal outside a string in `header` is at
/// most `max` (the length of the buffer).
///
/// # Errors
///
/// [`WireError::Safetensors`] quoting the first larger integer.
pub(crate) fn check_header_integers(header: &[u8], max: usize) -> Result<(), WireError> {
    let mut in_string = false;
    let mut escaped = false;
    let mut start = None;
    for (i, &b) in header.iter().chain(b" ").enumerate() {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
            continue;
        }
        if b.is_ascii_digit() {
            start.get_or_insert(i);
            continue;
        }
        if let Some(s) = start.take() {
            // The digits are ASCII, so this slice is UTF-8.
            let digits = std::str::from_utf8(&header[s..i]).unwrap_or_default();
            let fits = digits.parse::<u64>().is_ok_and(|v| v <= max as u64);
            if !fits {
                return Err(WireError::Safetensors {
                    reason: format!(
                        "its header declares a data offset or dimension of {} in a {max}-byte \
                         message",
                        excerpt(digits)
                    ),
                });
            }
        }
        in_string = b == b'"';
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_up_to_the_buffer_length_pass() {
        let header = br#"{"a":{"dtype":"U8","shape":[3,0],"data_offsets":[0,100]}}"#;
        assert_eq!(check_header_integers(header, 100), Ok(()));
        assert!(check_header_integers(header, 99).is_err());
    }

    #[test]
    fn digits_inside_strings_are_not_integers() {
        let header = br#"{"__metadata__":{"sequence":"18446744073709551615","k\"9":"99"}}"#;
        assert_eq!(check_header_integers(header, 10), Ok(()));
    }

    #[test]
    fn an_integer_past_u64_is_refused_and_quoted_capped() {
        let long = format!("[{}]", "9".repeat(500));
        let err = check_header_integers(long.as_bytes(), 1 << 20).unwrap_err();
        assert!(err.to_string().len() < 200, "{err}");
        let huge = br#"{"a":{"data_offsets":[0,18446744073709551608]}}"#;
        assert!(check_header_integers(huge, 1 << 20).is_err());
    }

    #[test]
    fn an_integer_at_the_end_of_the_header_is_checked() {
        assert!(check_header_integers(b"[1,2345", 100).is_err());
    }
}
