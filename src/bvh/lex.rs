//! Lines and tokens of a BVH file, each carrying its 1-based line number.
//!
//! Reads from any `BufRead` one line at a time, so a large motion is never held as text in
//! memory. Takes LF, CRLF, lone CR and any mix of them; rejects binary data.

use std::io::BufRead;

use super::{ParseError, ParseErrorKind};

/// A reader of logical lines. Line numbers count LF, CRLF and lone CR alike as one break.
pub(crate) struct Lines<R> {
    reader: R,
    /// Decoded text of the current chunk, with line breaks removed.
    text: String,
    /// Byte ranges in `text` of the lines still to hand out from this chunk.
    pieces: Vec<(usize, usize)>,
    next_piece: usize,
    /// Line number of the line most recently handed out (0 before the first).
    line: usize,
    at_eof: bool,
}

impl<R: BufRead> Lines<R> {
    pub(crate) fn new(reader: R) -> Self {
        Lines { reader, text: String::new(), pieces: Vec::new(), next_piece: 0, line: 0, at_eof: false }
    }

    /// The number of the line most recently returned, or of the last line at end of file.
    pub(crate) fn line(&self) -> usize {
        self.line.max(1)
    }

    /// The next line (without its line break), or `None` at end of file.
    pub(crate) fn next_line(&mut self) -> Result<Option<(usize, &str)>, ParseError> {
        if self.next_piece >= self.pieces.len() && !self.fill()? {
            return Ok(None);
        }
        let (start, end) = self.pieces[self.next_piece];
        self.next_piece += 1;
        self.line += 1;
        Ok(Some((self.line, &self.text[start..end])))
    }

    /// Reads the next physical chunk and splits it at lone CRs. Returns false at end of file.
    fn fill(&mut self) -> Result<bool, ParseError> {
        if self.at_eof {
            return Ok(false);
        }
        // The line's bytes become its text without a copy; the buffer comes back here.
        let mut raw = std::mem::take(&mut self.text).into_bytes();
        raw.clear();
        let read = self
            .reader
            .read_until(b'\n', &mut raw)
            .map_err(|e| ParseError { line: self.line + 1, kind: ParseErrorKind::Read(e.to_string()) })?;
        if read == 0 {
            self.at_eof = true;
            return Ok(false);
        }
        let mut len = raw.len();
        if raw.last() == Some(&b'\n') {
            len -= 1;
        } else {
            self.at_eof = true;
        }
        if len > 0 && raw.get(len - 1) == Some(&b'\r') {
            len -= 1;
        }
        // Control bytes and invalid UTF-8 never occur in a BVH file (names are ASCII).
        // A branch-free fold first (it vectorises); the position only when there is one.
        let any_control = raw.iter().take(len).fold(false, |acc, &b| acc | is_binary(b));
        let control = if any_control { raw.iter().take(len).position(|&b| is_binary(b)) } else { None };
        let mut text = match String::from_utf8(raw) {
            Ok(text) if control.is_none() => text,
            Ok(text) => return Err(self.binary(text.as_bytes(), control.unwrap_or(0))),
            Err(e) => {
                let col = control.unwrap_or(usize::MAX).min(e.utf8_error().valid_up_to());
                return Err(self.binary(e.as_bytes(), col));
            }
        };
        text.truncate(len);
        self.text = text;
        self.pieces.clear();
        self.next_piece = 0;
        let mut start = 0;
        if self.text.contains('\r') {
            for (i, b) in self.text.bytes().enumerate() {
                if b == b'\r' {
                    self.pieces.push((start, i));
                    start = i + 1;
                }
            }
        }
        self.pieces.push((start, self.text.len()));
        Ok(true)
    }

    fn binary(&self, bytes: &[u8], col: usize) -> ParseError {
        ParseError {
            line: self.line + 1,
            kind: ParseErrorKind::Binary { byte: bytes.get(col).copied().unwrap_or(0), column: col + 1 },
        }
    }
}

/// Control bytes that never occur in a text file (tab, CR and form feed do).
fn is_binary(b: u8) -> bool {
    b < 0x20 && !matches!(b, b'\t' | b'\r' | 0x0c)
}

/// One whitespace-separated word of the hierarchy and the line it stands on.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Token {
    pub line: usize,
    pub text: String,
}

/// A token stream over [`Lines`] for the HIERARCHY section, which is small.
pub(crate) struct Tokens<R> {
    pub lines: Lines<R>,
    /// Tokens of the current line not yet taken, in reverse order.
    pending: Vec<String>,
    pending_line: usize,
}

impl<R: BufRead> Tokens<R> {
    pub(crate) fn new(reader: R) -> Self {
        Tokens { lines: Lines::new(reader), pending: Vec::new(), pending_line: 0 }
    }

    /// The next token, reading further lines as needed; `None` at end of file.
    pub(crate) fn next(&mut self) -> Result<Option<Token>, ParseError> {
        while self.pending.is_empty() {
            let Some((line, text)) = self.lines.next_line()? else {
                return Ok(None);
            };
            self.pending = text.split_whitespace().rev().map(str::to_owned).collect();
            self.pending_line = line;
        }
        let text = self.pending.pop().unwrap_or_default();
        Ok(Some(Token { line: self.pending_line, text }))
    }

    /// The tokens left on the line of the token most recently taken.
    pub(crate) fn rest_of_line(&mut self) -> Vec<String> {
        let mut rest = std::mem::take(&mut self.pending);
        rest.reverse();
        rest
    }

    /// The line of the token most recently taken, or the last line read.
    pub(crate) fn line(&self) -> usize {
        if self.pending_line > 0 {
            self.pending_line
        } else {
            self.lines.line()
        }
    }

    /// True when the current line still has tokens.
    pub(crate) fn line_has_more(&self) -> bool {
        !self.pending.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_lines(text: &[u8]) -> Vec<(usize, String)> {
        let mut lines = Lines::new(text);
        let mut out = Vec::new();
        while let Some((n, l)) = lines.next_line().unwrap() {
            out.push((n, l.to_owned()));
        }
        out
    }

    #[test]
    fn line_endings_of_every_kind_count_once() {
        let got = all_lines(b"a\r\nb\nc\rd\r\n\ne");
        let want: Vec<(usize, String)> = [(1, "a"), (2, "b"), (3, "c"), (4, "d"), (5, ""), (6, "e")]
            .iter()
            .map(|&(n, s)| (n, s.to_owned()))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn invalid_utf8_is_binary() {
        let mut lines = Lines::new(&b"ab\x89PNG\n"[..]);
        let err = lines.next_line().unwrap_err();
        assert_eq!((err.line, err.kind), (1, ParseErrorKind::Binary { byte: 0x89, column: 3 }));
    }

    #[test]
    fn nul_byte_is_binary_with_its_line() {
        let mut lines = Lines::new(&b"HIERARCHY\nROOT \0x\n"[..]);
        lines.next_line().unwrap();
        let err = lines.next_line().unwrap_err();
        assert_eq!(err.line, 2);
        assert_eq!(err.kind, ParseErrorKind::Binary { byte: 0, column: 6 });
    }
}
