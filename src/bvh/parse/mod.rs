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
mod tests;
