//! Parse-error messages that quote at most a short excerpt of the text.
//!
//! The parsers' own messages quote the whole offending line (TOML, with a
//! caret line as long as the error's span) or the whole offending value
//! (serde's `invalid type: string "..."`), so one error on a 100 MB line
//! prints hundreds of megabytes. Every place that formats a file's parse
//! error in the simulator, dataset and evaluation crates goes through
//! [`toml_error_message`], [`json_error_message`],
//! [`json_line_error_message`] or [`cap_message`]: the
//! excerpt is at most [`EXCERPT_CHARS`] characters around the error position,
//! the parser's message at most [`MESSAGE_CHARS`], each cut marked with `…`.

/// Most characters of the text an error quotes around the error position
/// (default: `200`).
pub const EXCERPT_CHARS: usize = 200;

/// Most characters kept of a parser's own message (default: `300`).
pub const MESSAGE_CHARS: usize = 300;

/// `message` with at most `max_chars` characters: a longer one keeps its
/// start and ends with `… (N more characters)`.
pub fn cap_message(message: &str, max_chars: usize) -> String {
    match message.char_indices().nth(max_chars) {
        None => message.to_string(),
        Some((cut, _)) => {
            let more = message[cut..].chars().count();
            format!("{}… ({more} more characters)", &message[..cut])
        }
    }
}

/// Where an error is, and the excerpt of its line that an error quotes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Excerpt {
    /// 1-based line of the error position.
    pub line: usize,
    /// 1-based column (characters) of the error position in its line.
    pub column: usize,
    /// At most `max_chars` characters of the line around the position
    /// (control characters shown as spaces), `…` at each side that was cut.
    pub text: String,
    /// Characters of `text` before the error position.
    pub caret: usize,
}

impl Excerpt {
    /// The excerpt of `text` around byte offset `at` (clamped to the text
    /// and moved back to a character boundary), at most `max_chars`
    /// characters of its line.
    pub fn at(text: &str, at: usize, max_chars: usize) -> Self {
        let mut at = at.min(text.len());
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[at..].find('\n').map_or(text.len(), |i| at + i);
        let line = 1 + text.as_bytes()[..at]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        let column = 1 + text[line_start..at].chars().count();
        let before_budget = max_chars / 2;
        let mut start = at;
        for (taken, (i, _)) in text[line_start..at].char_indices().rev().enumerate() {
            if taken == before_budget {
                break;
            }
            start = line_start + i;
        }
        let before = text[start..at].chars().count();
        let after_budget = max_chars - before;
        let end = text[at..line_end]
            .char_indices()
            .nth(after_budget)
            .map_or(line_end, |(i, _)| at + i);
        let clean = |s: &str| -> String {
            s.chars()
                .map(|c| if c.is_control() { ' ' } else { c })
                .collect()
        };
        let mut quoted = String::new();
        let mut caret = before;
        if start > line_start {
            quoted.push('…');
            caret += 1;
        }
        quoted.push_str(&clean(&text[start..end]));
        if end < line_end {
            quoted.push('…');
        }
        Self {
            line,
            column,
            text: quoted,
            caret,
        }
    }

    /// The excerpt and a caret under the error position, each line indented
    /// with `  | `.
    pub fn render(&self) -> String {
        format!("  | {}\n  | {}^", self.text, " ".repeat(self.caret))
    }
}

/// A located parse error: `line L, column C: message` with the excerpt and
/// its caret below; the message capped at [`MESSAGE_CHARS`].
fn located(text: &str, at: usize, message: &str) -> String {
    let e = Excerpt::at(text, at, EXCERPT_CHARS);
    format!(
        "parse error at line {}, column {}: {}\n{}",
        e.line,
        e.column,
        cap_message(message.trim_end(), MESSAGE_CHARS),
        e.render()
    )
}

/// A TOML parse error of `text`, quoting at most [`EXCERPT_CHARS`]
/// characters of the line where it is.
pub fn toml_error_message(text: &str, error: &toml::de::Error) -> String {
    match error.span() {
        Some(span) => located(text, span.start, error.message()),
        // No position: the message (which then names the key) alone.
        None => cap_message(error.to_string().trim_end(), MESSAGE_CHARS),
    }
}

/// A JSON parse (or schema) error of `text`, quoting at most
/// [`EXCERPT_CHARS`] characters of the line where it is.
pub fn json_error_message(text: &str, error: &serde_json::Error) -> String {
    let full = error.to_string();
    if error.line() == 0 {
        return cap_message(&full, MESSAGE_CHARS);
    }
    let suffix = format!(" at line {} column {}", error.line(), error.column());
    let message = full.strip_suffix(&suffix).unwrap_or(&full);
    // serde_json counts lines from 1 and columns in bytes from 1.
    let line_start = if error.line() == 1 {
        Some(0)
    } else {
        text.match_indices('\n')
            .nth(error.line() - 2)
            .map(|(i, _)| i + 1)
    };
    match line_start {
        Some(start) => located(text, start + error.column().saturating_sub(1), message),
        None => cap_message(&full, MESSAGE_CHARS),
    }
}

/// A JSON parse (or schema) error of one line `text` of a JSON Lines file,
/// located by column only (the caller names the line), quoting at most
/// [`EXCERPT_CHARS`] characters around it.
pub fn json_line_error_message(text: &str, error: &serde_json::Error) -> String {
    let full = error.to_string();
    if error.line() == 0 {
        return cap_message(&full, MESSAGE_CHARS);
    }
    let suffix = format!(" at line {} column {}", error.line(), error.column());
    let message = full.strip_suffix(&suffix).unwrap_or(&full);
    let at = text
        .match_indices('\n')
        .nth(error.line().saturating_sub(2))
        .map_or(0, |(i, _)| if error.line() == 1 { 0 } else { i + 1 })
        + error.column().saturating_sub(1);
    let e = Excerpt::at(text, at, EXCERPT_CHARS);
    format!(
        "column {}: {}\n{}",
        e.column,
        cap_message(message.trim_end(), MESSAGE_CHARS),
        e.render()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_message_is_kept_and_a_long_one_is_cut() {
        assert_eq!(cap_message("short", 10), "short");
        let long = "é".repeat(1000);
        let capped = cap_message(&long, 10);
        assert_eq!(capped, format!("{}… (990 more characters)", "é".repeat(10)));
    }

    #[test]
    fn the_excerpt_of_a_huge_line_is_centred_on_the_position() {
        let text = format!("a = 1\nb = \"{}\nc = 2\n", "x".repeat(1_000_000));
        let at = 6 + 500_000;
        let e = Excerpt::at(&text, at, 200);
        assert_eq!((e.line, e.column), (2, 500_001));
        assert_eq!(e.text.chars().count(), 202, "{}", e.text);
        assert!(e.text.starts_with('…') && e.text.ends_with('…'));
        assert_eq!(e.caret, 101);
    }

    #[test]
    fn a_short_line_is_quoted_whole() {
        let text = "one\ntwo = \"x\"\nthree";
        let e = Excerpt::at(text, 10, 200);
        assert_eq!((e.line, e.column, e.caret), (2, 7, 6));
        assert_eq!(e.text, "two = \"x\"");
        assert_eq!(e.render(), "  | two = \"x\"\n  |       ^");
    }

    #[test]
    fn a_toml_error_on_a_huge_line_quotes_at_most_the_excerpt() {
        let text = format!("name = \"{}", "y".repeat(2_000_000));
        let error = toml::from_str::<toml::Table>(&text).unwrap_err();
        let message = toml_error_message(&text, &error);
        assert!(message.len() < 1_000, "{} bytes", message.len());
        assert!(message.contains("line 1"), "{message}");
    }

    #[test]
    fn a_json_error_quoting_a_huge_value_is_capped() {
        let text = format!("{{\n  \"a\": \"{}\"\n}}", "z".repeat(2_000_000));
        let error =
            serde_json::from_str::<std::collections::BTreeMap<String, u32>>(&text).unwrap_err();
        let message = json_error_message(&text, &error);
        assert!(message.len() < 1_500, "{} bytes", message.len());
        assert!(message.contains("line 2"), "{message}");
    }

    #[test]
    fn a_json_lines_error_is_located_by_column() {
        let line = format!("{{\"step\": \"{}\"}}", "w".repeat(100_000));
        let error =
            serde_json::from_str::<std::collections::BTreeMap<String, u32>>(&line).unwrap_err();
        let message = json_line_error_message(&line, &error);
        assert!(message.starts_with("column "), "{message}");
        assert!(message.len() < 1_500, "{} bytes", message.len());
    }
}
