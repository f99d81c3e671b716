//! Text files as labs write them: one place that turns bytes into lines for every text reader
//! of genu (CSV, TRC, STO/MOT, the TOML settings).
//!
//! # What is accepted
//! - Line ends `\n` (Unix), `\r\n` (Windows) and a lone `\r` (classic Mac OS, as in some Grand
//!   Challenge implant CSVs), even mixed in one file. Each line end counts as one line for the
//!   1-based line numbers of error messages.
//! - A UTF-8 byte-order mark (`EF BB BF`) at the start of the file, which Excel and many
//!   Windows tools write: it is dropped.
//! - A final line end is optional; it does not make an empty last line.

use std::borrow::Cow;
use std::path::Path;

/// The UTF-8 byte-order mark.
const BOM: &[u8] = b"\xEF\xBB\xBF";

/// `bytes` without a leading UTF-8 byte-order mark.
pub fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM).unwrap_or(bytes)
}

/// The lines of `bytes` (module docs) with 1-based numbers, without their line ends; `None` for
/// a line that is not UTF-8.
pub fn text_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, Option<&str>)> {
    let mut rest = strip_bom(bytes);
    let mut number = 0;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let end = rest
            .iter()
            .position(|&b| b == b'\n' || b == b'\r')
            .unwrap_or(rest.len());
        let line = &rest[..end];
        let skip = match rest.get(end..end + 2) {
            Some(b"\r\n") => 2,
            _ if end < rest.len() => 1,
            _ => 0,
        };
        rest = &rest[end + skip..];
        number += 1;
        Some((number, std::str::from_utf8(line).ok()))
    })
}

/// `text` with its byte-order mark dropped and every line end made `\n` (borrowed when it
/// already is so).
pub fn normalise(text: &str) -> Cow<'_, str> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.contains('\r') {
        Cow::Owned(text.replace("\r\n", "\n").replace('\r', "\n"))
    } else {
        Cow::Borrowed(text)
    }
}

/// Reads a UTF-8 text file, [`normalise`]d: for the readers that parse whole strings (TOML).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    let text = std::fs::read_to_string(path)?;
    Ok(normalise(&text).into_owned())
}

/// The 1-based line of `text` where a TOML parse error starts (its span; line 1 without one),
/// for messages that name the line.
pub fn toml_error_line(text: &str, error: &toml::de::Error) -> usize {
    error
        .span()
        .and_then(|s| text.get(..s.start))
        .map_or(1, |before| before.matches('\n').count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn lines(bytes: &[u8]) -> Vec<(usize, Option<&str>)> {
        text_lines(bytes).collect()
    }

    #[test]
    fn every_line_end_and_a_bom() {
        let expected = vec![(1, Some("a,b")), (2, Some("1,2")), (3, Some("3,4"))];
        for text in [
            "a,b\n1,2\n3,4\n",
            "a,b\r\n1,2\r\n3,4\r\n",
            "a,b\r1,2\r3,4\r",
            "a,b\r1,2\n3,4",
            "\u{feff}a,b\r\n1,2\r3,4",
        ] {
            assert_eq!(lines(text.as_bytes()), expected, "{text:?}");
            assert_eq!(normalise(text).trim_end(), "a,b\n1,2\n3,4", "{text:?}");
        }
        // Blank lines keep their numbers; a lone \r\n is one line end, \n\r two.
        assert_eq!(
            lines(b"a\r\n\r\nb\n\rc"),
            vec![
                (1, Some("a")),
                (2, Some("")),
                (3, Some("b")),
                (4, Some("")),
                (5, Some("c"))
            ]
        );
        assert!(lines(b"").is_empty());
        assert_eq!(lines(b"\xff\xfe\n"), vec![(1, None)]);
        assert!(matches!(normalise("x\ny"), Cow::Borrowed(_)));
    }

    proptest! {
        /// Whatever line end joins the lines, the same lines come back.
        #[test]
        fn line_ends_do_not_change_the_lines(
            rows in proptest::collection::vec("[a-z0-9,. ]{0,12}", 1..8),
            end in 0usize..3,
            bom in any::<bool>(),
        ) {
            let sep = ["\n", "\r\n", "\r"][end];
            let mut text = if bom { "\u{feff}".to_string() } else { String::new() };
            text.push_str(&rows.join(sep));
            let got: Vec<&str> = text_lines(text.as_bytes()).map(|(_, l)| l.unwrap()).collect();
            let want: Vec<&str> = rows.iter().map(String::as_str).collect();
            // A last empty row leaves no line of its own.
            let want = if want.last() == Some(&"") && rows.len() > 1 || want == [""] {
                want[..want.len() - 1].to_vec()
            } else {
                want
            };
            prop_assert_eq!(got, want);
        }
    }
}
