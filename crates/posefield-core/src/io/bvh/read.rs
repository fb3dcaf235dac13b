//! The BVH reader: hierarchy, then frames. One pass over the bytes, no recursion (a 1,000-deep
//! hierarchy is fine), allocations bounded by the file's size rather than by what it declares.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::hierarchy::{Channel, Hierarchy};

/// What the file says, before any interpretation.
pub(crate) struct RawBvh {
    pub hierarchy: Hierarchy,
    pub frame_time: f64,
    /// Channel values, frame-major (`frames × channels`).
    pub values: Vec<f64>,
    pub frames: usize,
}

/// A cursor over the bytes that knows its line number.
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
    file: &'a str,
}

impl<'a> Cursor<'a> {
    fn error(&self, message: impl Into<String>) -> Error {
        self.error_at(self.line, message)
    }

    fn error_at(&self, line: usize, message: impl Into<String>) -> Error {
        Error::Bvh {
            file: self.file.to_string(),
            line,
            message: message.into(),
        }
    }

    fn skip_space(&mut self) {
        while let Some(&c) = self.data.get(self.pos) {
            if c == b'\n' {
                self.line += 1;
            } else if !c.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
    }

    /// The next whitespace-separated token, or `None` at the end.
    fn token(&mut self) -> Option<&'a [u8]> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.data[start..self.pos])
    }

    fn expect_token(&mut self, what: &str) -> Result<&'a [u8]> {
        self.token()
            .ok_or_else(|| self.error(format!("file ends where {what} was expected")))
    }

    fn expect(&mut self, keyword: &str) -> Result<()> {
        let tok = self.expect_token(&format!("'{keyword}'"))?;
        if tok.eq_ignore_ascii_case(keyword.as_bytes()) {
            Ok(())
        } else {
            Err(self.error(format!("expected '{keyword}', found '{}'", show(tok))))
        }
    }

    /// The rest of the current line, trimmed (joint names may contain spaces).
    fn rest_of_line(&mut self) -> &'a [u8] {
        while matches!(self.data.get(self.pos), Some(b' ' | b'\t')) {
            self.pos += 1;
        }
        let start = self.pos;
        let end = memchr::memchr(b'\n', &self.data[start..]).map_or(self.data.len(), |i| start + i);
        self.pos = end;
        trim(&self.data[start..end])
    }

    fn number(&mut self, what: &str) -> Result<f64> {
        let tok = self.expect_token(what)?;
        parse_number(tok).map_err(|m| self.error(format!("{what}: {m}")))
    }

    fn vector(&mut self, what: &str) -> Result<DVec3> {
        Ok(DVec3::new(
            self.number(what)?,
            self.number(what)?,
            self.number(what)?,
        ))
    }
}

fn trim(mut s: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = s {
        if first.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    while let [rest @ .., last] = s {
        if last.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    s
}

/// A token shown in an error message (shortened, lossy UTF-8).
fn show(tok: &[u8]) -> String {
    // Printable text only: a binary file's bytes must not break the one-line message.
    let text: String = String::from_utf8_lossy(&tok[..tok.len().min(40)])
        .chars()
        .map(|c| {
            if c.is_control() || c == '\u{FFFD}' || c == '\u{85}' {
                '?'
            } else {
                c
            }
        })
        .collect();
    if tok.len() > 40 {
        format!("{text}...")
    } else {
        text
    }
}

fn parse_number(tok: &[u8]) -> std::result::Result<f64, String> {
    match fast_float2::parse::<f64, _>(tok) {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("value '{}' is not finite", show(tok))),
        Err(_) => Err(format!("expected a number, found '{}'", show(tok))),
    }
}

/// Parses a whole BVH file.
pub(crate) fn parse(data: &[u8], file: &str) -> Result<RawBvh> {
    let mut cur = Cursor::at_hierarchy(data, file)?;
    let hierarchy = parse_hierarchy(&mut cur)?;
    let (frames, frame_time, frames_line) = parse_motion_header(&mut cur)?;
    let channels: usize = hierarchy.channels.iter().map(Vec::len).sum();
    let values = parse_frames(&mut cur, frames, channels)?;
    // After the frames are read (each one a line of text), before they are expanded per joint.
    check_joint_frames(&cur, frames_line, frames, hierarchy.len())?;
    Ok(RawBvh {
        hierarchy,
        frame_time,
        values,
        frames,
    })
}

/// Parses only the HIERARCHY section (up to and including the `MOTION` keyword).
pub(crate) fn parse_header(data: &[u8], file: &str) -> Result<Hierarchy> {
    parse_hierarchy(&mut Cursor::at_hierarchy(data, file)?)
}

impl<'a> Cursor<'a> {
    /// A cursor past the `HIERARCHY` keyword of `data` (and a UTF-8 byte order mark before it).
    fn at_hierarchy(data: &'a [u8], file: &'a str) -> Result<Cursor<'a>> {
        let mut cur = Cursor {
            data,
            pos: 0,
            line: 1,
            file,
        };
        if data.iter().all(u8::is_ascii_whitespace) {
            return Err(cur.error("the file is empty; expected 'HIERARCHY'"));
        }
        if data.starts_with(&[0xEF, 0xBB, 0xBF]) {
            cur.pos = 3;
        }
        cur.expect("HIERARCHY")?;
        Ok(cur)
    }
}

/// The HIERARCHY section read so far: the joints, the ones still open, and what each has had.
#[derive(Default)]
struct HierarchyReader {
    h: Hierarchy,
    stack: Vec<usize>,
    has_offset: Vec<bool>,
    has_channels: Vec<bool>,
}

fn parse_hierarchy(cur: &mut Cursor) -> Result<Hierarchy> {
    let mut r = HierarchyReader::default();
    loop {
        let line = {
            cur.skip_space();
            cur.line
        };
        let tok = cur.token().ok_or_else(|| {
            cur.error("file ends inside the HIERARCHY section; expected 'MOTION'")
        })?;
        match tok.to_ascii_uppercase().as_slice() {
            b"ROOT" | b"JOINT" => r.open_joint(cur, line, tok.eq_ignore_ascii_case(b"ROOT"))?,
            b"OFFSET" => {
                let j = r.current(cur, line, "OFFSET")?;
                r.h.offsets[j] = cur.vector("OFFSET values")?;
                r.has_offset[j] = true;
            }
            b"CHANNELS" => {
                let j = r.current(cur, line, "CHANNELS")?;
                r.h.channels[j] = parse_channels(cur, line)?;
                r.has_channels[j] = true;
            }
            b"END" => {
                let j = r.current(cur, line, "End Site")?;
                cur.expect("Site")?;
                cur.expect("{")?;
                cur.expect("OFFSET")?;
                r.h.end_sites[j] = Some(cur.vector("End Site OFFSET values")?);
                cur.expect("}")?;
            }
            b"}" => r.close_joint(cur, line)?,
            b"MOTION" => return r.finish(cur, line),
            _ => {
                return Err(cur.error_at(
                    line,
                    format!(
                    "expected ROOT, JOINT, OFFSET, CHANNELS, End Site, '}}' or MOTION, found '{}'",
                    show(tok)
                ),
                ))
            }
        }
    }
}

impl HierarchyReader {
    /// The innermost open joint, for a `what` line.
    fn current(&self, cur: &Cursor, line: usize, what: &str) -> Result<usize> {
        self.stack
            .last()
            .copied()
            .ok_or_else(|| cur.error_at(line, format!("{what} outside any joint")))
    }

    /// A `ROOT name {` or `JOINT name {` line, past its keyword.
    fn open_joint(&mut self, cur: &mut Cursor, line: usize, is_root: bool) -> Result<()> {
        if is_root != self.stack.is_empty() {
            let msg = if is_root {
                "ROOT inside another joint; expected 'JOINT'"
            } else {
                "JOINT outside any ROOT; expected 'ROOT'"
            };
            return Err(cur.error_at(line, msg));
        }
        let mut name = cur.rest_of_line();
        let brace_on_line = name.ends_with(b"{");
        if brace_on_line {
            name = trim(&name[..name.len() - 1]);
        }
        if name.is_empty() {
            return Err(cur.error_at(line, "joint without a name"));
        }
        // Written back as `ROOT a{` (brace on the next line), `a{` would read as `a`.
        if name.ends_with(b"{") {
            return Err(cur.error_at(line, format!("joint name '{}' ends with '{{'", show(name))));
        }
        let name = String::from_utf8_lossy(name).into_owned();
        if self.h.names.contains(&name) {
            return Err(cur.error_at(line, format!("duplicate joint name '{name}'")));
        }
        if !brace_on_line {
            cur.expect("{")?;
        }
        let h = &mut self.h;
        h.names.push(name);
        h.parents.push(self.stack.last().copied());
        h.offsets.push(DVec3::ZERO);
        h.channels.push(Vec::new());
        h.end_sites.push(None);
        self.has_offset.push(false);
        self.has_channels.push(false);
        self.stack.push(h.names.len() - 1);
        Ok(())
    }

    /// A joint's closing `}`.
    fn close_joint(&mut self, cur: &Cursor, line: usize) -> Result<()> {
        let j = self
            .stack
            .pop()
            .ok_or_else(|| cur.error_at(line, "'}' without a matching '{'"))?;
        let names = &self.h.names;
        if !self.has_offset[j] {
            return Err(cur.error_at(line, format!("joint '{}' has no OFFSET", names[j])));
        }
        if !self.has_channels[j] {
            return Err(cur.error_at(line, format!("joint '{}' has no CHANNELS", names[j])));
        }
        Ok(())
    }

    /// The `MOTION` keyword: every joint must be closed.
    fn finish(self, cur: &Cursor, line: usize) -> Result<Hierarchy> {
        if let Some(&j) = self.stack.last() {
            return Err(cur.error_at(
                line,
                format!(
                    "MOTION while joint '{}' is still open; expected '}}'",
                    self.h.names[j]
                ),
            ));
        }
        if self.h.names.is_empty() {
            return Err(cur.error_at(line, "the hierarchy has no joints; expected 'ROOT'"));
        }
        Ok(self.h)
    }
}

fn parse_channels(cur: &mut Cursor, line: usize) -> Result<Vec<Channel>> {
    let count = cur.expect_token("a channel count")?;
    let count: usize = std::str::from_utf8(count)
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n <= 6)
        .ok_or_else(|| {
            cur.error_at(
                line,
                format!(
                    "expected a channel count from 0 to 6, found '{}'",
                    show(count)
                ),
            )
        })?;
    let mut channels = Vec::with_capacity(count);
    for _ in 0..count {
        let tok = cur.expect_token("a channel name")?;
        let channel = std::str::from_utf8(tok)
            .ok()
            .and_then(Channel::from_bvh_name)
            .ok_or_else(|| {
                cur.error(format!(
                    "unknown channel '{}'; expected one of Xposition, Yposition, Zposition, \
                     Xrotation, Yrotation, Zrotation",
                    show(tok)
                ))
            })?;
        if channels.contains(&channel) {
            return Err(cur.error(format!("channel '{}' listed twice", channel.bvh_name())));
        }
        channels.push(channel);
    }
    Ok(channels)
}

/// The frame count, the frame time and the line of `Frames:`.
fn parse_motion_header(cur: &mut Cursor) -> Result<(usize, f64, usize)> {
    let tok = cur.expect_token("'Frames:'")?;
    let frames_tok = if tok.eq_ignore_ascii_case(b"Frames:") {
        cur.expect_token("the number of frames")?
    } else if tok.len() > 7 && tok[..7].eq_ignore_ascii_case(b"Frames:") {
        &tok[7..]
    } else {
        return Err(cur.error(format!("expected 'Frames:', found '{}'", show(tok))));
    };
    let frames: usize = std::str::from_utf8(frames_tok)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            cur.error(format!(
                "expected a whole number of frames, found '{}'",
                show(frames_tok)
            ))
        })?;
    let frames_line = cur.line;
    cur.expect("Frame")?;
    let tok = cur.expect_token("'Time:'")?;
    let time = if tok.eq_ignore_ascii_case(b"Time:") {
        cur.number("frame time")?
    } else if tok.len() > 5 && tok[..5].eq_ignore_ascii_case(b"Time:") {
        parse_number(&tok[5..]).map_err(|m| cur.error(format!("frame time: {m}")))?
    } else {
        return Err(cur.error(format!("expected 'Time:', found '{}'", show(tok))));
    };
    if time <= 0.0 {
        return Err(cur.error(format!(
            "frame time must be a positive number of seconds, found {time}"
        )));
    }
    // The rest of the Frame Time line must be empty: frames start on the next line.
    let rest = cur.rest_of_line();
    if !rest.is_empty() {
        return Err(cur.error(format!("unexpected '{}' after the frame time", show(rest))));
    }
    if cur.pos < cur.data.len() {
        cur.pos += 1;
        cur.line += 1;
    }
    Ok((frames, time, frames_line))
}

/// A motion stores every joint at every frame, but a joint without channels costs no text: a
/// small file of many such joints over many short frames would expand a thousandfold in memory.
/// Real clips hold well under one joint-frame per byte (Bandai-Namco: about 0.02), so this allows
/// eight, and a million whatever the size.
const JOINT_FRAMES_PER_BYTE: usize = 8;
const JOINT_FRAMES_ALWAYS: usize = 1 << 20;

fn check_joint_frames(cur: &Cursor, line: usize, frames: usize, joints: usize) -> Result<()> {
    let limit = cur
        .data
        .len()
        .saturating_mul(JOINT_FRAMES_PER_BYTE)
        .max(JOINT_FRAMES_ALWAYS);
    if frames.saturating_mul(joints) <= limit {
        return Ok(());
    }
    let message = format!(
        "{frames} frames of {joints} joints is more than a {}-byte file can hold \
         (at most {limit} joint-frames): most joints have no channels",
        cur.data.len()
    );
    Err(cur.error_at(line, message))
}

fn parse_frames(cur: &mut Cursor, frames: usize, channels: usize) -> Result<Vec<f64>> {
    // Never trust the declared count for the allocation: each value takes at least two bytes.
    let remaining = cur.data.len() - cur.pos;
    let capacity = frames.saturating_mul(channels).min(remaining / 2 + 1);
    let mut values = Vec::with_capacity(capacity);
    let mut done = 0;
    while cur.pos < cur.data.len() {
        let start = cur.pos;
        let end = memchr::memchr(b'\n', &cur.data[start..]).map_or(cur.data.len(), |i| start + i);
        cur.pos = (end + 1).min(cur.data.len());
        let line_no = cur.line;
        cur.line += 1;
        let line = &cur.data[start..end];
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        if done == frames {
            return Err(cur.error_at(
                line_no,
                format!("more frame data than the {frames} frames declared by 'Frames:'"),
            ));
        }
        let before = values.len();
        parse_line(line, &mut values).map_err(|m| cur.error_at(line_no, m))?;
        let found = values.len() - before;
        if found != channels {
            return Err(cur.error_at(
                line_no,
                format!("expected {channels} values (the hierarchy declares {channels} channels), found {found}"),
            ));
        }
        done += 1;
    }
    if done < frames {
        return Err(cur.error_at(
            cur.line.saturating_sub(1).max(1),
            format!("file ends after {done} frames, but 'Frames:' declares {frames}"),
        ));
    }
    Ok(values)
}

fn parse_line(line: &[u8], out: &mut Vec<f64>) -> std::result::Result<(), String> {
    let mut pos = 0;
    while pos < line.len() {
        while pos < line.len() && line[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if pos == line.len() {
            break;
        }
        let start = pos;
        while pos < line.len() && !line[pos].is_ascii_whitespace() {
            pos += 1;
        }
        out.push(parse_number(&line[start..pos])?);
    }
    Ok(())
}
