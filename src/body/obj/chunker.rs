//! What `tobj` is given of an OBJ file ([`Chunker`]): the file with a marked group line every
//! few faces, and, for a pass of two over a large file, only its part of the element lines
//! ([`Elements`]); and where a file's faces begin ([`first_face`]), to split it by.

/// Marks a group name that [`Chunker`] made: the rest is the file's own group name.
pub(super) const CHUNK_MARK: char = '\u{1}';

/// Which of the file's element lines (`f` and `l`) a pass gives `tobj`; it gives every other
/// line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Elements {
    /// All of them.
    All,
    /// Those that start before this byte of the file.
    Before(u64),
    /// Those that start at or after it. The first one given, if its piece began before, is
    /// preceded by a marked group line, so that what it starts continues its group.
    From(u64),
}

impl Elements {
    fn keeps(self, at: u64) -> bool {
        match self {
            Elements::All => true,
            Elements::Before(split) => at < split,
            Elements::From(split) => at >= split,
        }
    }
}

/// Feeds `tobj` an OBJ with a `g` line repeating the current group's name (marked) after
/// every [`super::FACES_PER_CHUNK`] faces. `tobj` keeps a whole group's faces in a wide form until
/// the group ends (about 72 bytes a triangle); cut into pieces, a large single-group scan
/// needs a fraction of that. [`super::assemble`] joins the pieces back into their group.
///
/// The file is read in blocks and its lines found with `memchr`; the bytes pass through in
/// runs between the inserted lines, and `tobj` reads them where they lie (`BufRead`). Two
/// passes over one file, each given its part of the element lines ([`Elements`]), cut their
/// pieces at the same lines, as they count every face: the first pass's models followed by
/// the second's are one pass's, a piece the split falls in being two of its group.
pub(super) struct Chunker<R> {
    inner: R,
    faces_per_chunk: usize,
    faces: usize,
    group: String,
    elements: Elements,
    /// The file's bytes passed on (or left out) so far.
    passed: u64,
    /// Whether an element line of the current piece was left out.
    left_out: bool,
    /// Whether an element line has been given yet.
    given: bool,
    /// Bytes read from `inner` and not yet passed on: the start of a line not yet complete.
    window: Vec<u8>,
    /// Bytes ready for `tobj`, from `at`.
    out: Vec<u8>,
    at: usize,
    eof: bool,
}

impl<R: std::io::Read> Chunker<R> {
    pub(super) fn new(inner: R, faces_per_chunk: usize, elements: Elements) -> Self {
        Chunker {
            inner,
            faces_per_chunk,
            faces: 0,
            group: String::new(),
            elements,
            passed: 0,
            left_out: false,
            given: false,
            window: Vec::with_capacity(2 * BLOCK),
            out: Vec::with_capacity(2 * BLOCK),
            at: 0,
            eof: false,
        }
    }

    /// Reads on until some bytes are ready or the file ends.
    fn refill(&mut self) -> std::io::Result<()> {
        self.out.clear();
        self.at = 0;
        while self.out.is_empty() {
            if self.eof {
                // The last line, without its line break.
                let rest = std::mem::take(&mut self.window);
                self.pass_lines(&rest);
                return Ok(());
            }
            let filled = self.window.len();
            self.window.resize(filled + BLOCK, 0);
            let read = read_some(&mut self.inner, self.window.get_mut(filled..).unwrap_or_default());
            self.window.truncate(filled + *read.as_ref().unwrap_or(&0));
            let n = read?;
            self.eof = n == 0;
            if let Some(last) = memchr::memrchr(b'\n', self.window.get(filled..).unwrap_or_default()) {
                let complete: Vec<u8> = self.window.drain(..=filled + last).collect();
                self.pass_lines(&complete);
            }
        }
        Ok(())
    }

    /// Passes whole lines on, with a group line before each face past the chunk's count,
    /// noting each `o` or `g` line's name.
    fn pass_lines(&mut self, lines: &[u8]) {
        let mut run_start = 0;
        let mut line_start = 0;
        let span = |from: usize, to: usize| lines.get(from..to).unwrap_or_default();
        while line_start < lines.len() {
            let line_end =
                memchr::memchr(b'\n', span(line_start, lines.len())).map_or(lines.len(), |i| line_start + i + 1);
            let trimmed = span(line_start, line_end).trim_ascii_start();
            let word = |w: &[u8]| trimmed.starts_with(w) && matches!(trimmed.get(w.len()), Some(b' ' | b'\t'));
            if word(b"f") {
                self.faces += 1;
                if self.faces > self.faces_per_chunk {
                    self.faces = 1;
                    self.left_out = false;
                    self.cut(span(run_start, line_start));
                    run_start = line_start;
                }
            } else if let Some(name) = trimmed.strip_prefix(b"o ").or_else(|| trimmed.strip_prefix(b"g ")) {
                self.group = String::from_utf8_lossy(name).trim().to_owned();
                self.faces = 0;
                self.left_out = false;
            }
            if word(b"f") || word(b"l") {
                if !self.elements.keeps(self.passed + line_start as u64) {
                    // Left out: the run so far passes on, the line does not.
                    self.out.extend_from_slice(span(run_start, line_start));
                    run_start = line_end;
                    self.left_out = true;
                } else if !self.given {
                    self.given = true;
                    if self.left_out {
                        // The first given continues a piece the other pass began.
                        self.cut(span(run_start, line_start));
                        run_start = line_start;
                    }
                }
            }
            line_start = line_end;
        }
        self.out.extend_from_slice(span(run_start, lines.len()));
        self.passed += lines.len() as u64;
    }

    /// Passes `run` on, then a group line that continues the current group.
    fn cut(&mut self, run: &[u8]) {
        self.out.extend_from_slice(run);
        self.out.extend_from_slice(format!("g {CHUNK_MARK}{}\n", self.group).as_bytes());
    }
}

impl<R: std::io::Read> std::io::Read for Chunker<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let ready = std::io::BufRead::fill_buf(self)?;
        let n = buf.len().min(ready.len());
        if let (Some(to), Some(from)) = (buf.get_mut(..n), ready.get(..n)) {
            to.copy_from_slice(from);
        }
        std::io::BufRead::consume(self, n);
        Ok(n)
    }
}

impl<R: std::io::Read> std::io::BufRead for Chunker<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if self.at >= self.out.len() {
            self.refill()?;
        }
        Ok(self.out.get(self.at..).unwrap_or_default())
    }

    fn consume(&mut self, amount: usize) {
        self.at = (self.at + amount).min(self.out.len());
    }
}

/// Bytes read from the file at a time.
pub(super) const BLOCK: usize = 1 << 18;

/// [`std::io::Read::read`], again when interrupted.
pub(super) fn read_some(reader: &mut impl std::io::Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match reader.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            read => return read,
        }
    }
}

/// The byte offset of the file's first line that starts with `f `, if any: where its faces
/// begin (the split of a large file is only as even as this guess).
pub(super) fn first_face(mut file: impl std::io::Read) -> std::io::Result<Option<u64>> {
    const LINE: &[u8] = b"\nf ";
    let finder = memchr::memmem::Finder::new(LINE);
    let mut block = vec![0u8; BLOCK];
    // The end of the bytes before, so that a line start across two reads is seen; the file
    // offset of the block's first byte.
    let (mut carried, mut start) = (0usize, 0u64);
    loop {
        let n = read_some(&mut file, block.get_mut(carried..).unwrap_or_default())?;
        if n == 0 {
            return Ok(None);
        }
        let filled = carried + n;
        if let Some(i) = finder.find(block.get(..filled).unwrap_or_default()) {
            return Ok(Some(start + i as u64 + 1));
        }
        let keep = filled.min(LINE.len() - 1);
        block.copy_within(filled - keep..filled, 0);
        (carried, start) = (keep, start + (filled - keep) as u64);
    }
}

#[cfg(test)]
mod tests {
    use std::io::Read;

    use super::*;

    /// A reader that gives at most `step` bytes a call.
    struct Trickle<'a> {
        bytes: &'a [u8],
        step: usize,
    }

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.step.min(buf.len()).min(self.bytes.len());
            let (now, rest) = self.bytes.split_at(n);
            buf.get_mut(..n).unwrap_or_default().copy_from_slice(now);
            self.bytes = rest;
            Ok(n)
        }
    }

    #[test]
    fn the_first_face_is_found_wherever_reads_end() {
        let obj = b"# a scan\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 1 2 3\n";
        for step in [1, 2, 5, 64] {
            let found = first_face(Trickle { bytes: obj, step }).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(found, Some(40), "reads of {step} bytes");
        }
        assert_eq!(first_face(&b"v 0 0 0\n"[..]).unwrap_or_else(|e| panic!("{e}")), None);
    }

    #[test]
    fn the_chunker_adds_a_group_line_every_few_faces_wherever_reads_end() {
        let obj =
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n  f 1 2 3\r\nf\t1 2 3\ng legs \nf 1 2 3\nf 1 2 3\n\nf 1 2 3\nf 1 2 3";
        let m = CHUNK_MARK;
        let want = format!(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n  f 1 2 3\r\ng {m}\nf\t1 2 3\ng legs \nf 1 2 3\nf 1 2 3\n\ng {m}legs\n\
             f 1 2 3\nf 1 2 3"
        );
        for step in [1, 2, 3, 7, 64, 1 << 20] {
            let mut got = String::new();
            Chunker::new(Trickle { bytes: obj.as_bytes(), step }, 2, Elements::All)
                .read_to_string(&mut got)
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(got, want, "reads of {step} bytes");
        }
    }
}
