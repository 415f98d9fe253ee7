//! The BVH grammar: HIERARCHY (ROOT, JOINT, End Site, OFFSET, CHANNELS) and MOTION.
//!
//! Pure: takes text, returns a `Bvh` or a `ParseError` with its line. The hierarchy is
//! walked with an explicit stack, so nesting depth is bounded by memory, not by the call stack;
//! no count written in the file is used to size an allocation without a bound from the file's
//! real length.

#![warn(clippy::indexing_slicing)]

use std::io::BufRead;

use glam::Vec3;

use super::lex::{Lines, Token, Tokens};
use super::{Bvh, Channel, EndSite, Joint, JointId, Motion, ParseError, ParseErrorKind, Warning};

/// The most joints a file may have: joint ids are `u16`.
pub const MAX_JOINTS: usize = u16::MAX as usize;

/// Parses BVH text.
///
/// # Errors
/// A [`ParseError`] with the 1-based line of the first problem.
///
/// ```
/// let bvh = bvh2gltf::bvh::parse_str(
///     "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
///      End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n90 0 0\n",
/// )?;
/// assert_eq!(bvh.joints[0].name, "Hips");
/// assert_eq!(bvh.motion.frame(0), Some(&[90.0, 0.0, 0.0][..]));
/// # Ok::<(), bvh2gltf::bvh::ParseError>(())
/// ```
pub fn parse_str(text: &str) -> Result<Bvh, ParseError> {
    parse_reader(text.as_bytes(), Some(text.len() as u64))
}

/// Parses BVH text from a reader. `size_hint` is the length in bytes when known; it bounds
/// how much is reserved for the frames up front.
///
/// # Errors
/// A [`ParseError`] with the 1-based line of the first problem.
pub fn parse_reader<R: BufRead>(reader: R, size_hint: Option<u64>) -> Result<Bvh, ParseError> {
    let mut tokens = Tokens::new(reader);
    let mut hierarchy = Hierarchy::default();
    expect_keyword(&mut tokens, "HIERARCHY", "\"HIERARCHY\"")?;
    loop {
        let token = next_or_eof(&mut tokens, "\"ROOT\" or \"MOTION\"")?;
        match token.text.as_str() {
            "ROOT" => hierarchy.read_joint_tree(&mut tokens, token.line)?,
            "MOTION" => break,
            _ => return Err(unexpected(&token, "\"ROOT\" or \"MOTION\"")),
        }
    }
    if hierarchy.joints.is_empty() {
        return Err(ParseError {
            line: tokens.line(),
            kind: ParseErrorKind::expected("at least one ROOT before MOTION", "\"MOTION\""),
        });
    }
    let channel_count = hierarchy.channel_count;
    if channel_count == 0 {
        return Err(ParseError {
            line: tokens.line(),
            kind: ParseErrorKind::expected("at least one CHANNELS entry in the hierarchy", "none"),
        });
    }
    let declared_frames = read_frame_count(&mut tokens)?;
    let frame_time_secs = read_frame_time(&mut tokens)?;
    let mut warnings = std::mem::take(&mut hierarchy.warnings);
    let values = read_frames(tokens.lines, channel_count, declared_frames, size_hint, &mut warnings)?;
    let found = values.len() / channel_count;
    if found as u64 != declared_frames {
        warnings.push(Warning::FrameCount { declared: declared_frames, found });
    }
    Ok(Bvh {
        joints: hierarchy.joints,
        end_sites: hierarchy.end_sites,
        motion: Motion { frame_time_secs, declared_frames, channel_count, values },
        warnings,
    })
}

#[derive(Default)]
struct Hierarchy {
    joints: Vec<Joint>,
    names: std::collections::HashSet<String>,
    end_sites: Vec<EndSite>,
    channel_count: usize,
    warnings: Vec<Warning>,
}

/// A block being read: a joint, or an End Site (an index into `end_sites`).
enum Open {
    Joint { id: JointId, has_offset: bool },
    EndSite { index: usize, has_offset: bool },
}

impl Hierarchy {
    /// Reads one ROOT block, the ROOT keyword already taken.
    fn read_joint_tree<R: BufRead>(&mut self, tokens: &mut Tokens<R>, line: usize) -> Result<(), ParseError> {
        let root = self.open_joint(tokens, None, line)?;
        let mut stack = vec![Open::Joint { id: root, has_offset: false }];
        while let Some(open) = stack.last_mut() {
            let token = next_or_eof(tokens, "\"}\"")?;
            match (token.text.as_str(), open) {
                ("OFFSET", Open::Joint { id, has_offset }) => {
                    let offset = read_offset(tokens, &token)?;
                    self.joint_mut(*id).offset = offset;
                    *has_offset = true;
                }
                ("OFFSET", Open::EndSite { index, has_offset }) => {
                    let offset = read_offset(tokens, &token)?;
                    if let Some(site) = self.end_sites.get_mut(*index) {
                        site.offset = offset;
                    }
                    *has_offset = true;
                }
                ("CHANNELS", Open::Joint { id, .. }) => {
                    let id = *id;
                    let channels = read_channels(tokens, &token)?;
                    let first_channel = self.channel_count;
                    let joint = self.joint_mut(id);
                    if !joint.channels.is_empty() {
                        return Err(unexpected(&token, "one CHANNELS line per joint"));
                    }
                    let count = channels.len();
                    joint.first_channel = first_channel;
                    joint.channels = channels;
                    self.channel_count += count;
                }
                ("JOINT", Open::Joint { id, .. }) => {
                    let parent = *id;
                    let child = self.open_joint(tokens, Some(parent), token.line)?;
                    stack.push(Open::Joint { id: child, has_offset: false });
                }
                ("End", Open::Joint { id, .. }) => {
                    let parent = *id;
                    let site = next_or_eof(tokens, "\"Site\" after \"End\"")?;
                    if site.text != "Site" {
                        return Err(unexpected(&site, "\"Site\" after \"End\""));
                    }
                    expect_open_brace(tokens)?;
                    self.end_sites.push(EndSite { parent, offset: Vec3::ZERO });
                    stack.push(Open::EndSite { index: self.end_sites.len() - 1, has_offset: false });
                }
                ("}", Open::Joint { has_offset, id }) => {
                    if !*has_offset {
                        let name = self.joint_mut(*id).name.clone();
                        return Err(unexpected(&token, &format!("OFFSET in joint {name:?}")));
                    }
                    stack.pop();
                }
                ("}", Open::EndSite { has_offset, .. }) => {
                    if !*has_offset {
                        return Err(unexpected(&token, "OFFSET in End Site"));
                    }
                    stack.pop();
                }
                (_, Open::Joint { .. }) => {
                    return Err(unexpected(&token, "\"OFFSET\", \"CHANNELS\", \"JOINT\", \"End Site\" or \"}\""))
                }
                (_, Open::EndSite { .. }) => return Err(unexpected(&token, "\"OFFSET\" or \"}\"")),
            }
        }
        Ok(())
    }

    /// Reads a joint's name (the rest of the line) and its `{`, and adds the joint.
    fn open_joint<R: BufRead>(
        &mut self,
        tokens: &mut Tokens<R>,
        parent: Option<JointId>,
        line: usize,
    ) -> Result<JointId, ParseError> {
        let mut words = tokens.rest_of_line();
        let brace_on_line = words.last().is_some_and(|w| w == "{");
        if brace_on_line {
            words.pop();
        }
        if words.is_empty() {
            let keyword = if parent.is_some() { "JOINT" } else { "ROOT" };
            return Err(ParseError {
                line,
                kind: ParseErrorKind::expected(format!("a joint name after {keyword}"), "end of line"),
            });
        }
        if !brace_on_line {
            expect_open_brace(tokens)?;
        }
        if self.joints.len() >= MAX_JOINTS {
            return Err(ParseError { line, kind: ParseErrorKind::Limit { what: "joints", limit: MAX_JOINTS } });
        }
        let name = words.join(" ");
        if !self.names.insert(name.clone()) {
            self.warnings.push(Warning::DuplicateName { name: name.clone(), line });
        }
        let id = JointId(self.joints.len() as u16);
        self.joints.push(Joint {
            name,
            parent,
            offset: Vec3::ZERO,
            channels: Vec::new(),
            first_channel: self.channel_count,
            line,
        });
        Ok(id)
    }

    fn joint_mut(&mut self, id: JointId) -> &mut Joint {
        // Ids are only made by `open_joint`, as indices of pushed joints.
        #[allow(clippy::indexing_slicing)]
        &mut self.joints[id.index()]
    }
}

fn describe(token: Option<&Token>) -> String {
    match token {
        Some(t) => format!("{:?}", t.text),
        None => "end of file".to_owned(),
    }
}

fn unexpected(token: &Token, expected: &str) -> ParseError {
    ParseError { line: token.line, kind: ParseErrorKind::expected(expected, describe(Some(token))) }
}

fn next_or_eof<R: BufRead>(tokens: &mut Tokens<R>, expected: &str) -> Result<Token, ParseError> {
    tokens
        .next()?
        .ok_or_else(|| ParseError { line: tokens.line(), kind: ParseErrorKind::expected(expected, "end of file") })
}

fn expect_keyword<R: BufRead>(tokens: &mut Tokens<R>, keyword: &str, expected: &str) -> Result<Token, ParseError> {
    let token = next_or_eof(tokens, expected)?;
    if token.text == keyword {
        Ok(token)
    } else {
        Err(unexpected(&token, expected))
    }
}

fn expect_open_brace<R: BufRead>(tokens: &mut Tokens<R>) -> Result<(), ParseError> {
    expect_keyword(tokens, "{", "\"{\"").map(|_| ())
}

fn read_offset<R: BufRead>(tokens: &mut Tokens<R>, keyword: &Token) -> Result<Vec3, ParseError> {
    let words = tokens.rest_of_line();
    let numbers: Vec<f32> = words.iter().map_while(|w| number(w)).collect();
    match (numbers.as_slice(), words.get(numbers.len())) {
        (&[x, y, z], None) => Ok(Vec3::new(x, y, z)),
        (_, Some(bad)) if numbers.len() < 3 => Err(ParseError {
            line: keyword.line,
            kind: ParseErrorKind::expected("a finite number after OFFSET", format!("{bad:?}")),
        }),
        _ => Err(ParseError {
            line: keyword.line,
            kind: ParseErrorKind::expected(
                "3 numbers after OFFSET",
                format!("{} ({:?})", words.len(), words.join(" ")),
            ),
        }),
    }
}

fn read_channels<R: BufRead>(tokens: &mut Tokens<R>, keyword: &Token) -> Result<Vec<Channel>, ParseError> {
    let words = tokens.rest_of_line();
    let Some((count, names)) = words.split_first() else {
        return Err(ParseError {
            line: keyword.line,
            kind: ParseErrorKind::expected("a channel count after CHANNELS", "end of line"),
        });
    };
    let Ok(declared) = count.parse::<usize>() else {
        return Err(ParseError {
            line: keyword.line,
            kind: ParseErrorKind::expected("a channel count after CHANNELS", format!("{count:?}")),
        });
    };
    let channels = names
        .iter()
        .map(|n| Channel::from_name(n).ok_or_else(|| ParseErrorKind::UnknownChannel(n.clone())))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|kind| ParseError { line: keyword.line, kind })?;
    if channels.len() != declared {
        return Err(ParseError {
            line: keyword.line,
            kind: ParseErrorKind::ChannelCount { declared: count.clone(), found: names.len(), names: names.join(" ") },
        });
    }
    Ok(channels)
}

/// Reads `Frames: N` (also `Frames:N`).
fn read_frame_count<R: BufRead>(tokens: &mut Tokens<R>) -> Result<u64, ParseError> {
    const EXPECTED: &str = "\"Frames:\" and a frame count";
    let token = next_or_eof(tokens, EXPECTED)?;
    let Some(inline) = token.text.strip_prefix("Frames:") else {
        return Err(unexpected(&token, EXPECTED));
    };
    let count_text = if inline.is_empty() {
        if !tokens.line_has_more() {
            return Err(ParseError {
                line: token.line,
                kind: ParseErrorKind::expected("a frame count", "end of line"),
            });
        }
        next_or_eof(tokens, "a frame count")?.text
    } else {
        inline.to_owned()
    };
    count_text.parse::<u64>().map_err(|_| ParseError {
        line: token.line,
        kind: ParseErrorKind::expected("a whole number of frames after \"Frames:\"", format!("{count_text:?}")),
    })
}

/// Reads `Frame Time: T`, where T must be a positive, finite number of seconds.
fn read_frame_time<R: BufRead>(tokens: &mut Tokens<R>) -> Result<f64, ParseError> {
    const EXPECTED: &str = "\"Frame Time:\" and the seconds per frame";
    let first = next_or_eof(tokens, EXPECTED)?;
    let second = if first.text == "Frame" && tokens.line_has_more() { tokens.next()? } else { None };
    let inline = match second.as_ref().map(|t| t.text.as_str()) {
        Some(t) if t.starts_with("Time:") => t.trim_start_matches("Time:").to_owned(),
        _ => return Err(unexpected(&first, EXPECTED)),
    };
    let value_text = if inline.is_empty() {
        if !tokens.line_has_more() {
            return Err(ParseError {
                line: first.line,
                kind: ParseErrorKind::expected("a positive frame time in seconds", "end of line"),
            });
        }
        next_or_eof(tokens, "a frame time")?.text
    } else {
        inline
    };
    let extra = tokens.rest_of_line();
    match value_text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && extra.is_empty() => Ok(v),
        _ => Err(ParseError {
            line: first.line,
            kind: ParseErrorKind::expected(
                "a positive frame time in seconds after \"Frame Time:\"",
                format!("{:?}", std::iter::once(value_text).chain(extra).collect::<Vec<_>>().join(" ")),
            ),
        }),
    }
}

/// Reads frame lines to the end of the file.
fn read_frames<R: BufRead>(
    mut lines: Lines<R>,
    channel_count: usize,
    declared_frames: u64,
    size_hint: Option<u64>,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<f32>, ParseError> {
    // Every value takes at least two bytes of text ("0 "), so the file's length bounds what a
    // header can make us reserve. A little slack over the declared count: real headers are
    // often off by a frame or two, and growing a large Vec by doubling would briefly hold
    // three times the data.
    let bound = size_hint.map_or(0, |bytes| bytes / 2);
    let declared_values = declared_frames.saturating_mul(channel_count as u64);
    let slack = declared_values / 64 + channel_count as u64;
    let wanted = declared_values.saturating_add(slack).min(bound);
    let mut values: Vec<f32> = Vec::with_capacity(usize::try_from(wanted).unwrap_or(0));
    let mut frame = 0usize;
    // A short line is an error, unless it is the file's last line (a file cut short).
    let mut short: Option<(usize, usize)> = None;
    while let Some((line, text)) = lines.next_line()? {
        let start = values.len();
        let found = match push_numbers(text, channel_count, &mut values) {
            Ok(found) => found,
            Err(word) => {
                return Err(ParseError { line, kind: ParseErrorKind::expected("a finite number", format!("{word:?}")) })
            }
        };
        if found == 0 {
            continue;
        }
        if let Some((short_line, short_found)) = short {
            return Err(ParseError {
                line: short_line,
                kind: ParseErrorKind::ValueCount { frame: frame - 1, expected: channel_count, found: short_found },
            });
        }
        if found > channel_count {
            return Err(ParseError {
                line,
                kind: ParseErrorKind::ValueCount { frame, expected: channel_count, found },
            });
        }
        if found < channel_count {
            values.truncate(start);
            short = Some((line, found));
        }
        frame += 1;
    }
    if let Some((line, found)) = short {
        warnings.push(Warning::TruncatedFrame { line, found, expected: channel_count });
    }
    values.shrink_to_fit();
    Ok(values)
}

/// Parses the white-space separated numbers of a frame line, pushing at most `limit` of them
/// onto `out`. Returns how many words the line holds, or the first word that is not a finite
/// number. One pass over the bytes for the common case: frame lines are nearly all of a file.
fn push_numbers<'a>(text: &'a str, limit: usize, out: &mut Vec<f32>) -> Result<usize, &'a str> {
    let bytes = text.as_bytes();
    let mut found = 0;
    let mut i = 0;
    loop {
        while bytes.get(i).is_some_and(u8::is_ascii_whitespace) {
            i += 1;
        }
        if i >= bytes.len() {
            return Ok(found);
        }
        let start = i;
        let (end, fast) = scan_decimal(bytes, start);
        i = end;
        let clean_end = bytes.get(i).is_none_or(u8::is_ascii_whitespace);
        let value = match fast {
            Some(v) if clean_end => Some(v),
            _ => {
                while bytes.get(i).is_some_and(|b| !b.is_ascii_whitespace()) {
                    i += 1;
                }
                None
            }
        };
        found += 1;
        if found <= limit {
            let word = || text.get(start..i).unwrap_or_default();
            out.push(value.or_else(|| number(word())).ok_or_else(word)?);
        }
    }
}

/// Parses a number of the file: finite, in `f32` range, correctly rounded (bit for bit what
/// `str::parse::<f32>` gives, faster for plain decimals).
pub(crate) fn number(text: &str) -> Option<f32> {
    plain_decimal(text.as_bytes()).or_else(|| text.parse::<f32>().ok().filter(|v| v.is_finite()))
}

/// Exact powers of ten in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// [`scan_decimal`] over a whole word.
fn plain_decimal(text: &[u8]) -> Option<f32> {
    match scan_decimal(text, 0) {
        (end, value) if end == text.len() => value,
        _ => None,
    }
}

/// The fast path for what frame lines hold: `[-+]digits[.digits]` with at most 15 significant
/// digits, starting at `start`. Returns where the scan stopped and the value, if the fast path
/// could give it. `m / 10^k` with both exact in `f64` is the correctly rounded `f64`; rounding
/// that to `f32` gives the correctly rounded `f32` unless it lies exactly halfway between two
/// `f32`s, which is left to the standard parser, as is everything else (exponents, long or odd
/// text).
fn scan_decimal(bytes: &[u8], start: usize) -> (usize, Option<f32>) {
    let mut i = start;
    let negative = match bytes.get(i) {
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        _ => false,
    };
    let (mut mantissa, mut significant, mut fraction, mut seen_dot, mut any) = (0u64, 0u32, 0usize, false, false);
    while let Some(&b) = bytes.get(i) {
        if b.is_ascii_digit() {
            any = true;
            if significant < 16 {
                mantissa = mantissa * 10 + u64::from(b - b'0');
            }
            significant += u32::from(mantissa != 0);
            fraction += usize::from(seen_dot);
        } else if b == b'.' && !seen_dot {
            seen_dot = true;
        } else {
            break;
        }
        i += 1;
    }
    if !any || significant > 15 {
        return (i, None);
    }
    let magnitude = if mantissa == 0 {
        0.0
    } else {
        let Some(scale) = POW10.get(fraction) else { return (i, None) };
        let q = mantissa as f64 / scale;
        let below_f32 = q.to_bits() & ((1 << 29) - 1);
        if below_f32 == 1 << 28 || q < f64::from(f32::MIN_POSITIVE) || q > f64::from(f32::MAX) {
            return (i, None);
        }
        q as f32
    };
    (i, Some(if negative { -magnitude } else { magnitude }))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_JOINTS: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n";

    fn with_frames(frames: &str) -> String {
        format!("{TWO_JOINTS}{frames}")
    }

    fn err_of(text: &str) -> (usize, ParseErrorKind) {
        let e = parse_str(text).unwrap_err();
        (e.line, e.kind)
    }

    /// The fast path gives the standard parser's bits wherever it answers.
    #[test]
    fn plain_decimals_match_the_standard_parser() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut answered = 0;
        for i in 0..200_000u32 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = format!("{}", x % 10u64.pow(1 + i % 15));
            let point = (x >> 40) as usize % (digits.len() + 1);
            let sign = ["", "-", "+"][(x >> 50) as usize % 3];
            let text = format!("{sign}{}.{}", &digits[..point], &digits[point..]);
            let want = text.parse::<f32>().unwrap();
            if let Some(got) = plain_decimal(text.as_bytes()) {
                assert_eq!(got.to_bits(), want.to_bits(), "{text}");
                answered += 1;
            }
        }
        assert!(answered > 190_000, "fast path answered only {answered}");
        for text in ["-0.0000", "0", "-0", "12.", ".5", "+3.25"] {
            assert_eq!(plain_decimal(text.as_bytes()).map(f32::to_bits), text.parse::<f32>().ok().map(f32::to_bits));
        }
        for text in ["", "-", ".", "1e5", "1.2.3", "nan", "1,5", "12345678901234567"] {
            assert_eq!(plain_decimal(text.as_bytes()), None, "{text}");
        }
    }

    #[test]
    fn reads_hierarchy_and_frames() {
        let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n-0.0000 1e-05 .5 0 0 0 0 0 0\n")).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.joints[1].parent, Some(JointId(0)));
        assert_eq!(bvh.joints[1].offset, Vec3::new(0.0, 10.0, 0.0));
        assert_eq!(bvh.joints[1].first_channel, 6);
        assert_eq!(bvh.end_sites, vec![EndSite { parent: JointId(1), offset: Vec3::new(0.0, 5.0, 0.0) }]);
        assert_eq!(bvh.motion.frame_count(), 2);
        assert_eq!(bvh.motion.frame(1).unwrap()[..3], [0.0, 1e-5, 0.5]);
        assert!(bvh.warnings.is_empty());
    }

    #[test]
    fn frame_count_mismatch_is_a_warning() {
        let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9\n")).unwrap();
        assert_eq!(bvh.motion.frame_count(), 3);
        assert_eq!(bvh.warnings, vec![Warning::FrameCount { declared: 2, found: 3 }]);
    }

    #[test]
    fn cut_last_line_is_dropped_with_a_warning() {
        let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4")).unwrap();
        assert_eq!(bvh.motion.frame_count(), 1);
        assert_eq!(bvh.warnings[0], Warning::TruncatedFrame { line: 20, found: 4, expected: 9 });
    }

    #[test]
    fn short_line_in_the_middle_is_an_error() {
        let (line, kind) = err_of(&with_frames("1 2 3 4 5 6 7 8\n1 2 3 4 5 6 7 8 9\n"));
        assert_eq!((line, kind), (19, ParseErrorKind::ValueCount { frame: 0, expected: 9, found: 8 }));
    }

    #[test]
    fn long_line_is_an_error() {
        let (line, kind) = err_of(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9 10\n"));
        assert_eq!((line, kind), (20, ParseErrorKind::ValueCount { frame: 1, expected: 9, found: 10 }));
    }

    #[test]
    fn nan_and_infinity_are_rejected() {
        for bad in ["nan", "inf", "-infinity", "1e39"] {
            let (line, kind) = err_of(&with_frames(&format!("1 2 3 4 {bad} 6 7 8 9\n")));
            assert_eq!((line, kind), (19, ParseErrorKind::expected("a finite number", format!("{bad:?}"))));
        }
    }

    #[test]
    fn absurd_declared_frames_do_not_allocate() {
        let text = TWO_JOINTS.replace("Frames: 2", "Frames: 18446744073709551615") + "1 2 3 4 5 6 7 8 9\n";
        let bvh = parse_str(&text).unwrap();
        assert_eq!(bvh.motion.frame_count(), 1);
        assert!(bvh.motion.values.capacity() <= 9);
    }

    #[test]
    fn frames_and_frame_time_may_be_glued_or_padded() {
        let text = TWO_JOINTS.replace("Frames: 2\nFrame Time: 0.5", "Frames:1\nFrame Time:    .0083333");
        let bvh = parse_str(&(text + "1 2 3 4 5 6 7 8 9 \n")).unwrap();
        assert!((bvh.motion.frame_time_secs - 0.0083333).abs() < 1e-12);
    }

    #[test]
    fn bad_frame_times() {
        for (bad, found) in [("0", "\"0\""), ("-0.1", "\"-0.1\""), ("NaN", "\"NaN\""), ("x", "\"x\"")] {
            let text = TWO_JOINTS.replace("Frame Time: 0.5", &format!("Frame Time: {bad}"));
            let (line, kind) = err_of(&text);
            assert_eq!(line, 18);
            assert_eq!(kind, ParseErrorKind::expected("a positive frame time in seconds after \"Frame Time:\"", found));
        }
    }

    #[test]
    fn several_roots_and_names_with_punctuation() {
        let text = "HIERARCHY\nROOT mixamorig:Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n}\nROOT upperleg01.L_2 {\nOFFSET 1 0 0\nCHANNELS 2 Xposition Zrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n1 2 3\n";
        let bvh = parse_str(text).unwrap();
        assert_eq!(bvh.roots().count(), 2);
        assert_eq!(bvh.joints[1].name, "upperleg01.L_2");
        assert_eq!(bvh.joints[1].first_channel, 1);
    }

    #[test]
    fn deep_nesting_does_not_overflow() {
        let nested = |depth: usize| {
            let mut text = String::from("HIERARCHY\nROOT j\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
            for i in 0..depth {
                text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n"));
            }
            text.push_str(&"}\n".repeat(depth + 1));
            text + "MOTION\nFrames: 1\nFrame Time: 1\n0\n"
        };
        let bvh = parse_str(&nested(60_000)).unwrap();
        assert_eq!(bvh.joints.len(), 60_001);
        assert_eq!(bvh.joints[60_000].parent, Some(JointId(59_999)));
        let err = parse_str(&nested(MAX_JOINTS)).unwrap_err();
        assert_eq!(err.kind, ParseErrorKind::Limit { what: "joints", limit: MAX_JOINTS });
    }
}
