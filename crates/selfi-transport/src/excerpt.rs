//! Untrusted text quoted in an error message, capped so that a hostile or
//! corrupt message cannot make the log line as long as itself.

/// Most characters of untrusted text an error message quotes.
pub const MAX_QUOTED_CHARS: usize = 64;

/// `text` capped at [`MAX_QUOTED_CHARS`] (see [`capped`]).
pub fn excerpt(text: &str) -> String {
    capped(text, MAX_QUOTED_CHARS)
}

/// `text`, or its first `max` characters followed by `...` and the total
/// length when it is longer; control characters are escaped.
pub fn capped(text: &str, max: usize) -> String {
    let count = text.chars().count();
    let head: String = text
        .chars()
        .take(max)
        .flat_map(char::escape_debug)
        .collect();
    if count > max {
        format!("{head}... ({count} characters)")
    } else {
        head
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_quoted_whole() {
        assert_eq!(excerpt("lab-1"), "lab-1");
    }

    #[test]
    fn long_text_is_capped_with_its_length() {
        let long = "x".repeat(10_000);
        let quoted = excerpt(&long);
        assert!(quoted.len() < 100, "{quoted}");
        assert!(quoted.ends_with("... (10000 characters)"));
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(excerpt("a\nb\0"), "a\\nb\\0");
    }
}
