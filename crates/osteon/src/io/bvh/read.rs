//! The BVH reader: one pass over the bytes.
//!
//! The hierarchy is read as tokens (whitespace of any kind separates them, and `{` and
//! `}` stand alone even when glued to a name), with an explicit stack instead of
//! recursion so that deep nesting cannot overflow. The MOTION section is read line by
//! line, with no allocation per line: numbers go straight into the clip's channel
//! array. Memory stays proportional to the file: the declared frame count never sizes
//! an allocation by itself.

use super::frame_scan;
use super::{Policy, ReadOptions, Warning, WarningKind};
use crate::channels::{Channel, ChannelLayout};
use crate::clip::Clip;
use crate::io::number::{self, parse_f32_at};
use crate::io::{Error, ParseError};
use crate::skeleton::{JointDef, Skeleton};
use glam::{Quat, Vec3};
use std::path::Path;

/// Frames a hierarchy without channels may declare: each is a copy of the rest pose.
const MAX_EMPTY_FRAMES: u64 = 1_000_000;

/// A BVH file read: the clip, the frame count its header declared, and what was worth
/// a warning.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub clip: Clip,
    pub declared_frames: usize,
    pub warnings: Vec<Warning>,
}

/// Every problem found in a file, for `osteon validate`.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub errors: Vec<ParseError>,
    pub warnings: Vec<Warning>,
}

/// Reads a BVH file with the default options.
pub fn read_bvh(path: impl AsRef<Path>) -> Result<Bvh, Error> {
    read_bvh_with(path, &ReadOptions::default())
}

pub fn read_bvh_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Bvh, Error> {
    let path = path.as_ref();
    let bytes = read_file(path)?;
    parse_bvh(&bytes, options).map_err(|e| Error::Parse(e.in_file(path)))
}

/// Reads the file, refusing at once one that does not start like a BVH file, so that a
/// large file of something else is not loaded whole.
fn read_file(path: &Path) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut head = vec![0u8; 4096];
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::io(path, e)),
        }
    }
    head.truncate(n);
    let bom = if head.starts_with(&[0xef, 0xbb, 0xbf]) {
        3
    } else {
        0
    };
    let start = head[bom..]
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .map(|s| s + bom);
    if let Some(s) = start {
        let word = &head[s..head.len().min(s + 9)];
        if head.len() - s >= 9 && !word.eq_ignore_ascii_case(b"HIERARCHY") {
            let mut c = Cursor::new(&head);
            c.skip_ws();
            let tok = c.token();
            return Err(Error::Parse(
                c.error_at(
                    &tok,
                    format!("expected HIERARCHY, found {}", tok.describe()),
                )
                .in_file(path),
            ));
        }
    }
    let mut bytes = head;
    f.read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    Ok(bytes)
}

/// Parses BVH text; the first error found stops it.
pub fn parse_bvh(bytes: &[u8], options: &ReadOptions) -> Result<Bvh, ParseError> {
    finish_parse(Parser::new(bytes, *options, 1))
}

/// [`parse_bvh`] by the careful reader alone: in order, byte by byte, without the
/// block scanner or the pieces read on all cores. The reference that differential
/// tests and the fuzzer hold the fast ways to.
#[doc(hidden)]
pub fn parse_bvh_careful(bytes: &[u8], options: &ReadOptions) -> Result<Bvh, ParseError> {
    let mut p = Parser::new(bytes, *options, 1);
    p.scan = false;
    #[cfg(feature = "parallel")]
    {
        p.parallel_bytes = usize::MAX;
    }
    finish_parse(p)
}

fn finish_parse(mut p: Parser) -> Result<Bvh, ParseError> {
    let result = p.run();
    match (result, p.errors.into_iter().next()) {
        (_, Some(e)) => Err(e),
        (Some(bvh), None) => Ok(bvh),
        (None, None) => Err(ParseError::new(1, 1, "the file could not be read")),
    }
}

/// Parses BVH text and lists every problem: all bad frame lines, not just the first.
pub fn validate_bvh(bytes: &[u8], options: &ReadOptions) -> Report {
    let mut p = Parser::new(bytes, *options, 1000);
    let result = p.run();
    let mut warnings = p.warnings;
    if let Some(b) = result {
        warnings = b.warnings;
    }
    Report {
        errors: p.errors,
        warnings,
    }
}

#[derive(Clone, Copy)]
struct Token<'a> {
    text: &'a [u8],
    line: usize,
    column: usize,
}

impl Token<'_> {
    fn is(&self, word: &str) -> bool {
        self.text.eq_ignore_ascii_case(word.as_bytes())
    }

    fn describe(&self) -> String {
        if self.text.is_empty() {
            "the end of the file".to_string()
        } else {
            let s = String::from_utf8_lossy(&self.text[..self.text.len().min(40)]);
            format!("'{s}'")
        }
    }
}

/// A position in the text with its line and column.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    line_start: usize,
}

#[inline(always)]
fn is_blank(b: u8) -> bool {
    b == b' ' || b == b'\t' || b == 0x0b || b == 0x0c
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        // A UTF-8 byte order mark is skipped.
        let pos = if bytes.starts_with(&[0xef, 0xbb, 0xbf]) {
            3
        } else {
            0
        };
        Cursor {
            bytes,
            pos,
            line: 1,
            line_start: pos,
        }
    }

    fn column(&self) -> usize {
        self.pos - self.line_start + 1
    }

    fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }

    /// Consumes one line ending (LF, CRLF or a lone CR) if there is one.
    #[inline(always)]
    fn newline(&mut self) -> bool {
        match self.bytes.get(self.pos) {
            Some(b'\n') => self.pos += 1,
            Some(b'\r') => {
                self.pos += 1;
                if self.bytes.get(self.pos) == Some(&b'\n') {
                    self.pos += 1;
                }
            }
            _ => return false,
        }
        self.line += 1;
        self.line_start = self.pos;
        true
    }

    #[inline(always)]
    fn skip_blanks(&mut self) {
        // Indentation eight spaces at a time (hierarchies are indented deeply).
        while let Some(word) = self.bytes.get(self.pos..self.pos + 8) {
            let x =
                u64::from_le_bytes(word.try_into().expect("eight bytes")) ^ 0x2020_2020_2020_2020;
            if x != 0 {
                self.pos += x.trailing_zeros() as usize / 8;
                break;
            }
            self.pos += 8;
        }
        while let Some(&b) = self.bytes.get(self.pos) {
            if !is_blank(b) {
                break;
            }
            self.pos += 1;
        }
    }

    fn skip_ws(&mut self) {
        loop {
            self.skip_blanks();
            if !self.newline() {
                break;
            }
        }
    }

    /// Whether only blanks remain on this line.
    fn at_line_end(&mut self) -> bool {
        self.skip_blanks();
        matches!(self.bytes.get(self.pos), None | Some(b'\n') | Some(b'\r'))
    }

    /// The next token after whitespace: `{`, `}`, or a run of other non-space bytes.
    fn token(&mut self) -> Token<'a> {
        self.skip_ws();
        let (line, column, start) = (self.line, self.column(), self.pos);
        if let Some(&b) = self.bytes.get(self.pos) {
            if b == b'{' || b == b'}' {
                self.pos += 1;
            } else {
                while let Some(&b) = self.bytes.get(self.pos) {
                    if b.is_ascii_whitespace() || is_blank(b) || b == b'{' || b == b'}' {
                        break;
                    }
                    self.pos += 1;
                }
            }
        }
        Token {
            text: &self.bytes[start..self.pos],
            line,
            column,
        }
    }

    fn peek_token(&mut self) -> Token<'a> {
        let (p, l, s) = (self.pos, self.line, self.line_start);
        let t = self.token();
        (self.pos, self.line, self.line_start) = (p, l, s);
        t
    }

    fn error_at(&self, tok: &Token, message: impl Into<String>) -> ParseError {
        ParseError::new(tok.line, tok.column, message)
    }

    fn error_here(&self, message: impl Into<String>) -> ParseError {
        ParseError::new(self.line, self.column(), message)
    }
}

/// A joint being read, with the line it was declared on.
struct PendingJoint {
    def: JointDef,
    line: usize,
    has_offset: bool,
}

struct Parser<'a> {
    c: Cursor<'a>,
    /// Joint names so far, with the line each was declared on.
    names: std::collections::HashMap<String, usize>,
    /// The last line of the MOTION section that held data.
    last_data_line: usize,
    options: ReadOptions,
    max_errors: usize,
    errors: Vec<ParseError>,
    warnings: Vec<Warning>,
    /// Frame text from this size on is read in pieces on all cores (tests lower it).
    #[cfg(feature = "parallel")]
    parallel_bytes: usize,
    /// Whether the frame lines go to the block scanner first (tests compare it with
    /// the careful reader alone).
    scan: bool,
}

fn parse_f32(tok: &Token) -> Option<f32> {
    number::parse_f32(tok.text)
}

impl<'a> Parser<'a> {
    fn new(bytes: &'a [u8], options: ReadOptions, max_errors: usize) -> Self {
        Parser {
            c: Cursor::new(bytes),
            names: std::collections::HashMap::new(),
            last_data_line: 0,
            options,
            max_errors,
            errors: Vec::new(),
            warnings: Vec::new(),
            #[cfg(feature = "parallel")]
            parallel_bytes: PARALLEL_BYTES,
            scan: true,
        }
    }

    /// Records an error; `false` when no more are wanted.
    fn fail(&mut self, e: ParseError) -> bool {
        self.errors.push(e);
        self.errors.len() < self.max_errors
    }

    fn run(&mut self) -> Option<Bvh> {
        match self.hierarchy() {
            Ok(joints) => self.motion(joints),
            Err(e) => {
                self.fail(e);
                None
            }
        }
    }

    fn expect_keyword(&mut self, word: &str) -> Result<Token<'a>, ParseError> {
        let t = self.c.token();
        if t.is(word) {
            Ok(t)
        } else {
            Err(self
                .c
                .error_at(&t, format!("expected {word}, found {}", t.describe())))
        }
    }

    /// A `{`; the error names what it opens (`what` is only formatted then).
    fn expect_open(&mut self, what: impl std::fmt::Display) -> Result<(), ParseError> {
        let t = self.c.token();
        if t.text == b"{" {
            Ok(())
        } else {
            Err(self.c.error_at(
                &t,
                format!("expected '{{' to open {what}, found {}", t.describe()),
            ))
        }
    }

    /// A joint name: the tokens up to the end of the line or a `{`, joined by spaces.
    fn name(&mut self, keyword: &Token) -> Result<Option<String>, ParseError> {
        let mut parts: Vec<&[u8]> = Vec::new();
        while !self.c.at_line_end() {
            if self.c.bytes[self.c.pos] == b'{' {
                break;
            }
            let t = self.c.token();
            if t.text == b"}" {
                return Err(self.c.error_at(&t, "expected a joint name, found '}'"));
            }
            parts.push(t.text);
        }
        if parts.is_empty() {
            return Ok(None);
        }
        let joined = parts.join(&b' ');
        match String::from_utf8(joined) {
            Ok(s) => Ok(Some(s)),
            Err(_) => Err(self
                .c
                .error_at(keyword, "expected a joint name in UTF-8, found other bytes")),
        }
    }

    fn offset(&mut self) -> Result<Vec3, ParseError> {
        let mut v = [0.0f32; 3];
        for (k, slot) in v.iter_mut().enumerate() {
            let t = self.c.token();
            *slot = parse_f32(&t).ok_or_else(|| {
                self.c.error_at(
                    &t,
                    format!(
                        "expected a finite number (OFFSET value {} of 3), found {}",
                        k + 1,
                        t.describe()
                    ),
                )
            })?;
        }
        Ok(Vec3::from(v))
    }

    fn channels(&mut self) -> Result<ChannelLayout, ParseError> {
        let t = self.c.token();
        let n = std::str::from_utf8(t.text)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|&n| n <= 6)
            .ok_or_else(|| {
                self.c.error_at(
                    &t,
                    format!(
                        "expected a channel count from 0 to 6, found {}",
                        t.describe()
                    ),
                )
            })?;
        let mut list = Vec::with_capacity(n);
        let mut first = None;
        for k in 0..n {
            let t = self.c.token();
            first.get_or_insert(t);
            let ch = Channel::parse(t.text).ok_or_else(|| {
                self.c.error_at(
                    &t,
                    format!(
                        "expected channel {} of {n} (Xposition ... Zrotation), found {}",
                        k + 1,
                        t.describe()
                    ),
                )
            })?;
            list.push(ch);
        }
        ChannelLayout::new(&list).map_err(|dup| {
            let at = first.unwrap_or(t);
            self.c
                .error_at(&at, format!("channel {} is listed twice", dup.name()))
        })
    }

    fn hierarchy(&mut self) -> Result<Vec<PendingJoint>, ParseError> {
        self.expect_keyword("HIERARCHY")?;
        let mut joints: Vec<PendingJoint> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        loop {
            let t = self.c.token();
            if stack.is_empty() {
                if t.is("ROOT") {
                    self.open_joint(&t, None, &mut joints, &mut stack)?;
                } else if t.is("MOTION") || t.text.is_empty() {
                    if joints.is_empty() {
                        return Err(self
                            .c
                            .error_at(&t, format!("expected ROOT, found {}", t.describe())));
                    }
                    if t.text.is_empty() {
                        self.warnings.push(Warning {
                            line: Some(t.line),
                            kind: WarningKind::NoMotion,
                        });
                    }
                    return Ok(joints);
                } else {
                    return Err(self.c.error_at(
                        &t,
                        format!("expected ROOT or MOTION, found {}", t.describe()),
                    ));
                }
                continue;
            }
            let top = *stack.last().expect("non-empty");
            if t.is("OFFSET") {
                if joints[top].has_offset {
                    return Err(self.c.error_at(&t, "a second OFFSET for this joint"));
                }
                joints[top].def.rest.translation = self.offset()?;
                joints[top].has_offset = true;
            } else if t.is("CHANNELS") {
                joints[top].def.channels = self.channels()?;
            } else if t.is("JOINT") {
                self.open_joint(&t, Some(top), &mut joints, &mut stack)?;
            } else if t.is("End") {
                self.end_site(&t, top, &mut joints)?;
            } else if t.text == b"}" {
                if !joints[top].has_offset {
                    return Err(self.c.error_at(
                        &t,
                        format!("joint '{}' closes without an OFFSET", joints[top].def.name),
                    ));
                }
                stack.pop();
            } else {
                return Err(self.c.error_at(
                    &t,
                    format!(
                        "expected OFFSET, CHANNELS, JOINT, End Site or '}}' in joint '{}', found {}",
                        joints[top].def.name,
                        t.describe()
                    ),
                ));
            }
        }
    }

    fn open_joint(
        &mut self,
        keyword: &Token,
        parent: Option<usize>,
        joints: &mut Vec<PendingJoint>,
        stack: &mut Vec<usize>,
    ) -> Result<(), ParseError> {
        let name = self.name(keyword)?.ok_or_else(|| {
            self.c.error_at(
                keyword,
                format!(
                    "expected a joint name after {}",
                    String::from_utf8_lossy(keyword.text)
                ),
            )
        })?;
        let name = self.unique_name(name, keyword)?;
        self.expect_open(format_args!("joint '{name}'"))?;
        joints.push(PendingJoint {
            def: JointDef::new(name, parent, Vec3::ZERO),
            line: keyword.line,
            has_offset: false,
        });
        stack.push(joints.len() - 1);
        Ok(())
    }

    /// The name itself when it is new; a duplicate is an error naming both lines, or
    /// (lenient) gets the first free `name_2`, `name_3` ... with a warning.
    fn unique_name(&mut self, name: String, at: &Token) -> Result<String, ParseError> {
        let line = at.line;
        let Some(&first_line) = self.names.get(&name) else {
            self.names.insert(name.clone(), line);
            return Ok(name);
        };
        if self.options.duplicate_names == Policy::Error {
            return Err(ParseError::new(
                line,
                at.column,
                format!("joint name '{name}' is already used on line {first_line}; names must be unique"),
            ));
        }
        let renamed = self.free_name(&name, 2, |k| format!("{name}_{k}"));
        self.names.insert(renamed.clone(), line);
        self.warnings.push(Warning {
            line: Some(line),
            kind: WarningKind::RenamedDuplicate {
                name,
                renamed: renamed.clone(),
                first_line,
            },
        });
        Ok(renamed)
    }

    /// `base` if free, else the first free `candidate(k)` for k = `from`, `from + 1` ...
    fn free_name(&self, base: &str, from: usize, candidate: impl Fn(usize) -> String) -> String {
        if !self.names.contains_key(base) {
            return base.to_string();
        }
        (from..)
            .map(candidate)
            .find(|n| !self.names.contains_key(n))
            .expect("some suffix is free")
    }

    fn end_site(
        &mut self,
        keyword: &Token,
        parent: usize,
        joints: &mut Vec<PendingJoint>,
    ) -> Result<(), ParseError> {
        let t = self.c.token();
        if !t.is("Site") {
            return Err(self.c.error_at(
                &t,
                format!("expected Site after End, found {}", t.describe()),
            ));
        }
        let given = self.name(keyword)?;
        let name = match given {
            Some(n) => self.unique_name(n, keyword)?,
            None => {
                // Unnamed end sites are named after their joint, as `osteon fk` lists them.
                let base = format!("{}_end", joints[parent].def.name);
                let n = self.free_name(&base, 1, |k| format!("{base}{k}"));
                self.names.insert(n.clone(), keyword.line);
                n
            }
        };
        self.expect_open("End Site")?;
        let mut offset = None;
        loop {
            let t = self.c.token();
            if t.is("OFFSET") && offset.is_none() {
                offset = Some(self.offset()?);
            } else if t.is("CHANNELS") {
                let layout = self.channels()?;
                if !layout.is_empty() {
                    return Err(self.c.error_at(&t, "an End Site cannot have channels"));
                }
            } else if t.text == b"}" {
                break;
            } else {
                return Err(self.c.error_at(
                    &t,
                    format!(
                        "expected OFFSET or '}}' in End Site, found {}",
                        t.describe()
                    ),
                ));
            }
        }
        let offset =
            offset.ok_or_else(|| self.c.error_here("End Site closes without an OFFSET"))?;
        joints.push(PendingJoint {
            def: JointDef::end_site(name, parent, offset),
            line: keyword.line,
            has_offset: true,
        });
        Ok(())
    }

    /// `Frames: N` and `Frame Time: T`, with or without spaces around the colon.
    fn label_value(&mut self, words: &[&str]) -> Result<Token<'a>, ParseError> {
        let label = words.join(" ");
        let first = self.c.peek_token();
        let bad = |c: &Cursor| {
            c.error_at(
                &first,
                format!("expected '{label}:', found {}", first.describe()),
            )
        };
        for w in words {
            self.c.skip_ws();
            let end = self.c.pos + w.len();
            if end > self.c.bytes.len()
                || !self.c.bytes[self.c.pos..end].eq_ignore_ascii_case(w.as_bytes())
            {
                return Err(bad(&self.c));
            }
            self.c.pos = end;
        }
        self.c.skip_blanks();
        if self.c.bytes.get(self.c.pos) != Some(&b':') {
            return Err(bad(&self.c));
        }
        self.c.pos += 1;
        Ok(self.c.token())
    }

    fn motion(&mut self, pending: Vec<PendingJoint>) -> Option<Bvh> {
        let lines: Vec<usize> = pending.iter().map(|j| j.line).collect();
        let defs: Vec<JointDef> = pending.into_iter().map(|j| j.def).collect();
        let skeleton = match Skeleton::new(defs) {
            Ok(s) => s,
            Err(e) => {
                self.fail(ParseError::new(1, 1, e.to_string()));
                return None;
            }
        };
        self.skeleton_warnings(&skeleton, &lines);
        let no_motion = self
            .warnings
            .iter()
            .any(|w| w.kind == WarningKind::NoMotion);
        if no_motion {
            let clip = Clip::new(skeleton, 1.0 / 30.0, Vec::new(), Vec::new()).ok()?;
            return Some(self.finish(clip, 0));
        }
        let header = (|| {
            let t = self.label_value(&["Frames"])?;
            let frames = std::str::from_utf8(t.text)
                .ok()
                .and_then(|s| s.parse::<u64>().ok())
                .ok_or_else(|| {
                    self.c.error_at(
                        &t,
                        format!("expected a whole number of frames, found {}", t.describe()),
                    )
                })?;
            let t = self.label_value(&["Frame", "Time"])?;
            let dt = match fast_float2::parse::<f64, _>(t.text) {
                Ok(v) if v.is_finite() && v > 0.0 => v,
                Ok(v) if v.is_finite() => {
                    return Err(self.c.error_at(
                        &t,
                        format!("expected a positive frame time in seconds, found {v}"),
                    ))
                }
                _ => {
                    return Err(self.c.error_at(
                        &t,
                        format!("expected a frame time in seconds, found {}", t.describe()),
                    ))
                }
            };
            if !self.c.at_line_end() {
                let t = self.c.token();
                return Err(self.c.error_at(
                    &t,
                    format!(
                        "expected the end of the Frame Time line, found {}",
                        t.describe()
                    ),
                ));
            }
            Ok((frames, dt))
        })();
        let (declared, dt) = match header {
            Ok(h) => h,
            Err(e) => {
                self.fail(e);
                return None;
            }
        };
        let header_line = self.c.line;
        let per_frame = skeleton.channel_count();
        let remaining = self.c.bytes.len() - self.c.pos;
        let (values, read, lines) = self.frames(per_frame, declared, remaining)?;
        let declared_usize = declared.min(usize::MAX as u64) as usize;
        if (lines as u64) < declared {
            let msg = format!(
                "the frame data ends at line {} after {read} frames, Frames: declares {declared}",
                self.last_data_line
            );
            if self.options.missing_frames == Policy::Error {
                self.fail(ParseError::new(self.last_data_line, 1, msg));
                return None;
            }
            self.warnings.push(Warning {
                line: Some(header_line),
                kind: WarningKind::MissingFrames {
                    declared: declared_usize,
                    read,
                },
            });
        } else if (lines as u64) > declared {
            if self.options.extra_frames == Policy::Error {
                self.fail(ParseError::new(
                    header_line,
                    1,
                    format!("Frames: declares {declared} frames, the file has {read} frame lines"),
                ));
                return None;
            }
            self.warnings.push(Warning {
                line: Some(header_line),
                kind: WarningKind::ExtraFrames {
                    declared: declared_usize,
                    read,
                },
            });
        }
        if !self.errors.is_empty() {
            return None;
        }
        let clip = if per_frame == 0 {
            // No channels: every frame is the rest pose.
            let j = skeleton.len();
            let rot: Vec<Quat> = (0..read)
                .flat_map(|_| skeleton.rest().iter().map(|t| t.rotation))
                .collect();
            let tr: Vec<Vec3> = (0..read)
                .flat_map(|_| skeleton.rest().iter().map(|t| t.translation))
                .collect();
            debug_assert_eq!(rot.len(), read * j);
            Clip::new(skeleton, dt, rot, tr)
        } else {
            Clip::from_channels(skeleton, dt, values, self.options.positions)
        };
        match clip {
            Ok(clip) => Some(self.finish(clip, declared_usize)),
            Err(e) => {
                self.fail(ParseError::new(header_line, 1, e.to_string()));
                None
            }
        }
    }

    fn finish(&mut self, clip: Clip, declared_frames: usize) -> Bvh {
        Bvh {
            clip,
            declared_frames,
            warnings: std::mem::take(&mut self.warnings),
        }
    }

    fn skeleton_warnings(&mut self, sk: &Skeleton, lines: &[usize]) {
        let mut zero = Vec::new();
        for i in 0..sk.len() {
            let layout = sk.channels(i);
            let offset = sk.offset(i);
            let ambiguous = layout.channels().any(|c| match c {
                Channel::Position(a) => offset[a.index()] != 0.0,
                Channel::Rotation(_) => false,
            });
            if ambiguous {
                self.warnings.push(Warning {
                    line: Some(lines[i]),
                    kind: WarningKind::AmbiguousPositions {
                        joint: sk.name(i).to_string(),
                    },
                });
            }
            if sk.parent(i).is_some() && offset == Vec3::ZERO && !layout.has_position() {
                zero.push(sk.name(i).to_string());
            }
        }
        if !zero.is_empty() {
            self.warnings.push(Warning {
                line: None,
                kind: WarningKind::ZeroLengthBones { joints: zero },
            });
        }
    }

    /// A file cut in the middle of its last frame line (a copy that stopped, a capture
    /// that crashed): with the lenient option the text ends before that line, with a
    /// warning, so that the frames before it are read. The line must hold fewer values
    /// than a frame, or end the file with its last value cut to something that is not
    /// a number; each value before the last must be a number.
    fn drop_cut_last_line(&mut self, per_frame: usize) {
        let bytes = self.c.bytes;
        let is_end = |b: u8| b == b'\n' || b == b'\r';
        let mut end = bytes.len();
        while end > self.c.pos && (is_end(bytes[end - 1]) || is_blank(bytes[end - 1])) {
            end -= 1;
        }
        let start = bytes[self.c.pos..end]
            .iter()
            .rposition(|&b| is_end(b))
            .map(|i| self.c.pos + i + 1);
        // The Frame Time line is not a frame line.
        let Some(start) = start else { return };
        let tokens: Vec<&[u8]> = bytes[start..end]
            .split(|&b| is_blank(b))
            .filter(|t| !t.is_empty())
            .collect();
        let number = |t: &&[u8]| parse_f32_at(t, 0).is_some_and(|(_, e)| e == t.len());
        let Some((last, before)) = tokens.split_last() else {
            return;
        };
        // Fewer values than a frame, or all of them with the last cut inside a number
        // ("-", "1.5e") where the file ends without a line end.
        let short = tokens.len() < per_frame
            || (tokens.len() == per_frame && end == bytes.len() && !number(last));
        if !short || !before.iter().all(number) {
            return;
        }
        // Lines counted as the cursor counts them: LF, CRLF or a lone CR.
        let rest = &bytes[self.c.pos..start];
        let newlines = rest.iter().filter(|&&b| b == b'\n').count()
            + rest
                .windows(2)
                .filter(|w| w[0] == b'\r' && w[1] != b'\n')
                .count()
            + usize::from(rest.last() == Some(&b'\r'));
        self.warnings.push(Warning {
            line: Some(self.c.line + newlines),
            kind: WarningKind::CutFrameLine {
                values: tokens.len(),
                channels: per_frame,
            },
        });
        self.c.bytes = &bytes[..start];
    }

    /// The frame lines: returns the values and the number of frames read. Stops early
    /// (None) once the error budget is spent.
    /// Returns the values, the frames read and the frame lines seen (bad ones included).
    fn frames(
        &mut self,
        per_frame: usize,
        declared: u64,
        remaining: usize,
    ) -> Option<(Vec<f32>, usize, usize)> {
        // Each value takes at least two bytes ("0 "): never reserve more than the file
        // could hold, whatever Frames: says.
        let cap = (declared.min(u32::MAX as u64) as usize)
            .saturating_mul(per_frame)
            .min(remaining / 2 + per_frame);
        self.last_data_line = self.c.line;
        if self.options.missing_frames == Policy::Warn {
            self.drop_cut_last_line(per_frame);
        }
        #[cfg(feature = "parallel")]
        if per_frame > 0 && remaining >= self.parallel_bytes {
            if let Some(r) = self.frames_parallel(per_frame) {
                return Some(r);
            }
        }
        let mut values: Vec<f32> = Vec::with_capacity(cap);
        let (errors, max_errors) = (&mut self.errors, self.max_errors);
        let lines = read_frame_lines(&mut self.c, per_frame, &mut values, self.scan, |e| {
            errors.push(e);
            errors.len() < max_errors
        })?;
        let (read, bad_lines) = (lines.read, lines.bad);
        if let Some(l) = lines.last_data_line {
            self.last_data_line = l;
        }
        if per_frame == 0 {
            // No channels: the frame lines are empty and the declared count is all
            // there is; every frame is the rest pose, so bound what it may cost.
            if declared > MAX_EMPTY_FRAMES {
                self.fail(ParseError::new(
                    self.last_data_line,
                    1,
                    format!("Frames: declares {declared} frames for a hierarchy with no channels (at most {MAX_EMPTY_FRAMES})"),
                ));
                return None;
            }
            return Some((values, declared as usize, declared as usize));
        }
        Some((values, read, read + bad_lines))
    }
}

/// Frame text from this size on is parsed on all cores (feature `parallel`).
#[cfg(feature = "parallel")]
const PARALLEL_BYTES: usize = 256 * 1024;

/// What [`frame_lines`] found.
struct FrameLines {
    /// Frame lines read.
    read: usize,
    /// Frame lines that were not (an error was reported for each).
    bad: usize,
    /// The line number of the last frame line read, if any.
    last_data_line: Option<usize>,
}

/// The frame lines from the cursor to the end of its text: by the block scanner when
/// `scan`, as far as it can, then by [`frame_lines`] from the line it stopped at.
fn read_frame_lines(
    c: &mut Cursor,
    per_frame: usize,
    values: &mut Vec<f32>,
    scan: bool,
    fail: impl FnMut(ParseError) -> bool,
) -> Option<FrameLines> {
    let mut found = FrameLines {
        read: 0,
        bad: 0,
        last_data_line: None,
    };
    if scan {
        let s = frame_scan::scan(c.bytes, c.pos, (c.line, c.line_start), per_frame, values);
        (c.pos, c.line, c.line_start) = (s.end, s.line, s.line_start);
        (found.read, found.last_data_line) = (s.read, s.last_data_line);
    }
    frame_lines(c, per_frame, values, found, fail)
}

/// The frame lines from the cursor (a line start, or the rest of the header line) to
/// the end of its text: the values of each line of `per_frame` numbers appended to
/// `values`, counted on from `found` (the lines before, read another way). A bad line
/// is handed to `fail` (its values dropped) and skipped, until `fail` answers `false`:
/// then `None`.
fn frame_lines(
    c: &mut Cursor,
    per_frame: usize,
    values: &mut Vec<f32>,
    mut found: FrameLines,
    mut fail: impl FnMut(ParseError) -> bool,
) -> Option<FrameLines> {
    let bytes = c.bytes;
    loop {
        // Start of a line (or of the rest of the header line).
        c.skip_blanks();
        if c.at_end() {
            break;
        }
        if c.newline() {
            continue;
        }
        let line_start_len = values.len();
        let mut bad: Option<ParseError> = None;
        loop {
            match parse_f32_at(bytes, c.pos) {
                Some((v, end)) => {
                    values.push(v);
                    c.pos = end;
                }
                None => {
                    let t = c.token();
                    bad = Some(c.error_at(
                        &t,
                        format!("expected a finite number, found {}", t.describe()),
                    ));
                    break;
                }
            }
            c.skip_blanks();
            match bytes.get(c.pos) {
                None | Some(b'\n') | Some(b'\r') => break,
                _ => {}
            }
        }
        let count = values.len() - line_start_len;
        if bad.is_none() && count != per_frame {
            bad = Some(ParseError::new(
                c.line,
                1,
                format!(
                    "frame line {} has {count} values, the hierarchy has {per_frame} channels",
                    found.read + found.bad + 1
                ),
            ));
        }
        if let Some(e) = bad {
            values.truncate(line_start_len);
            found.bad += 1;
            if !fail(e) {
                return None;
            }
            // Skip the rest of the line and go on, to report every bad line.
            while !c.at_line_end() {
                c.token();
            }
        } else {
            found.read += 1;
            found.last_data_line = Some(c.line);
        }
    }
    Some(found)
}

#[cfg(feature = "parallel")]
impl Parser<'_> {
    /// The frame lines cut into pieces at line ends and read on all cores; `None` at
    /// the first bad line of any piece, and the caller reads them again in order to
    /// report every error with its line.
    fn frames_parallel(&mut self, per_frame: usize) -> Option<(Vec<f32>, usize, usize)> {
        use rayon::prelude::*;
        // The rest of the Frame Time line holds no values (checked): start after it.
        self.c.skip_blanks();
        self.c.newline();
        let (bytes, start) = (self.c.bytes, self.c.pos);
        let scan = self.scan;
        let pieces = 4 * rayon::current_num_threads();
        let mut cuts = vec![start];
        for k in 1..pieces {
            let target = start + (bytes.len() - start) * k / pieces;
            let last = *cuts.last().expect("cuts");
            let cut = match bytes[target.max(last)..].iter().position(|&b| b == b'\n') {
                Some(i) => target.max(last) + i + 1,
                None => bytes.len(),
            };
            if cut > last && cut < bytes.len() {
                cuts.push(cut);
            }
        }
        cuts.push(bytes.len());
        let parsed: Vec<(Vec<f32>, FrameLines, usize)> = cuts
            .par_windows(2)
            .map(|w| {
                let mut c = Cursor {
                    bytes: &bytes[..w[1]],
                    pos: w[0],
                    line: 0,
                    line_start: w[0],
                };
                let mut values = Vec::with_capacity((w[1] - w[0]) / 2 + per_frame);
                let lines = read_frame_lines(&mut c, per_frame, &mut values, scan, |_| false)?;
                Some((values, lines, c.line))
            })
            .collect::<Option<_>>()?;
        // Lines were counted from 0 in each piece.
        let mut values = Vec::with_capacity(parsed.iter().map(|p| p.0.len()).sum());
        let (mut read, mut line) = (0, self.c.line);
        for (v, lines, newlines) in &parsed {
            values.extend_from_slice(v);
            read += lines.read;
            if let Some(l) = lines.last_data_line {
                self.last_data_line = line + l;
            }
            line += newlines;
        }
        self.c.pos = bytes.len();
        self.c.line = line;
        Some((values, read, read))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: &str = "HIERARCHY\nROOT Bras\n{\n OFFSET 20 20 0\n CHANNELS 1 Zrotation\n JOINT AvantBras\n {\n  OFFSET 80 0 0\n  CHANNELS 1 Zrotation\n  End Site\n  {\n   OFFSET 20 0 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n0 0\n90 -90\n";

    #[test]
    fn reads_a_small_arm() {
        let b = parse_bvh(ARM.as_bytes(), &ReadOptions::default()).unwrap();
        let sk = b.clip.skeleton();
        assert_eq!(sk.names(), ["Bras", "AvantBras", "AvantBras_end"]);
        assert_eq!(sk.parents(), [-1, 0, 1]);
        assert_eq!(b.clip.num_frames(), 2);
        assert_eq!(b.clip.frame_time(), 0.5);
        assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    }

    #[test]
    fn errors_name_line_and_column() {
        let bad = ARM.replace("80 0 0", "80 zero 0");
        let e = parse_bvh(bad.as_bytes(), &ReadOptions::default()).unwrap_err();
        assert_eq!((e.line, e.column), (8, 13), "{e}");
        assert!(e.message.contains("'zero'"), "{e}");
    }

    /// A frame text of `per_frame` values a line in the forms motion capture writes
    /// and some it rarely does, with blanks, LF or CRLF ends, blank lines.
    fn frame_text(next: &mut impl FnMut() -> u64, per_frame: usize, frames: usize) -> String {
        let crlf = next().is_multiple_of(3);
        let mut text = String::from(if crlf { "\r\n" } else { "\n" });
        for _ in 0..frames {
            if next().is_multiple_of(9) {
                text += if crlf { " \r\n" } else { "\n" };
            }
            for v in 0..per_frame {
                let blanks = [" ", "  ", "\t", "   ", " \u{b}", "\u{c} "];
                if v > 0 || next().is_multiple_of(4) {
                    text += blanks[(next() % blanks.len() as u64) as usize];
                }
                let sign = ["", "", "-", "+"][(next() % 4) as usize];
                let x = next();
                let number = match x % 12 {
                    0 => "0".to_string(),
                    1 => format!("{}", x >> 40),
                    2..=4 => format!("{:.6}", (x >> 11) as f64 / (1u64 << 53) as f64 * 180.0),
                    5 => format!("{:.4}", (x >> 20) as f64 / 1e4),
                    6 => format!(".{}", (x >> 50) % 1000),
                    7 => format!("{}.", (x >> 50) % 1000),
                    // Halfway between two f32 (the ties go to even), and exact.
                    8 => ["16777217", "33554435", "0.5", "16777219.0"][((x >> 30) % 4) as usize]
                        .to_string(),
                    // Longer than the 16 bytes read at once, and exponents.
                    9 => format!("{}.{:012}", x >> 44, x % 1_000_000_000_000),
                    10 => format!("{}e-{}", (x >> 50) % 100, (x >> 20) % 9),
                    _ => format!("{:.2}", (x >> 11) as f64 / (1u64 << 53) as f64 * 1e5),
                };
                text += sign;
                text += &number;
            }
            if next().is_multiple_of(5) {
                text += " ";
            }
            text += if crlf { "\r\n" } else { "\n" };
        }
        if next().is_multiple_of(4) {
            text.pop();
            if crlf {
                text.pop();
            }
        }
        text
    }

    /// The block scanner against the careful reader: on plain frame lines it must read
    /// them to the end (on a processor with AVX2); on spoiled ones it stops at a line
    /// start and the careful reader goes on; either way every value bit for bit, the
    /// counts, every error and the line bookkeeping are the careful reader's alone.
    #[test]
    fn the_block_scanner_reads_as_the_careful_reader_does() {
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let spoilers: [&[u8]; 12] = [
            b"x",
            b"\r",
            b"-",
            b".",
            b"1.2.3",
            b"--1",
            b"nan",
            b"{",
            b"\0",
            b"7\n",
            b" 12345678901234567890123456789012345678901234567890123456789012345678901234567890",
            b"\n\n",
        ];
        let mut scanned = 0;
        for case in 0..3000 {
            let per_frame = 1 + (next() % 70) as usize;
            let frames = (next() % 12) as usize;
            let head = "Frame Time: 0.1";
            let mut bytes =
                format!("{head}{}", frame_text(&mut next, per_frame, frames)).into_bytes();
            let spoiled = case % 3 == 0 && bytes.len() > head.len();
            if spoiled {
                for _ in 0..1 + next() % 2 {
                    let at = head.len() + (next() as usize % (bytes.len() - head.len()));
                    let s = spoilers[(next() % spoilers.len() as u64) as usize];
                    bytes.splice(at..at, s.iter().copied());
                }
            }
            let text = String::from_utf8_lossy(&bytes);
            // The careful reader alone, and the scanner followed by it: the same
            // values bit for bit, counts, errors (every one), and line bookkeeping.
            let read = |scan: bool| {
                let mut c = Cursor::new(&bytes);
                (c.pos, c.line) = (head.len(), 3);
                let mut values = vec![f32::NAN];
                let mut errors = Vec::new();
                let lines = read_frame_lines(&mut c, per_frame, &mut values, scan, |e| {
                    errors.push(e);
                    true
                });
                let bits: Vec<u32> = values.iter().map(|f| f.to_bits()).collect();
                let counts = lines.map(|l| (l.read, l.bad, l.last_data_line));
                (bits, counts, errors, c.pos, c.line, c.line_start)
            };
            assert_eq!(read(true), read(false), "case {case}: {text:?}");
            // Where the scanner alone stops: the end of a clean text, else a line start.
            let mut got = vec![f32::NAN];
            let s = frame_scan::scan(&bytes, head.len(), (3, 0), per_frame, &mut got);
            assert!(
                s.end == head.len() || s.end == bytes.len() || bytes[s.end - 1] == b'\n',
                "case {case}: stopped at {} inside a line: {text:?}",
                s.end
            );
            if s.end == bytes.len() {
                scanned += 1;
            } else {
                assert!(
                    spoiled || !crate::cpu::has_avx2(),
                    "case {case}: plain frame lines not scanned to the end: {text:?}"
                );
            }
        }
        if crate::cpu::has_avx2() {
            assert!(scanned > 1500, "{scanned}");
        }
    }

    /// The pieces read on all cores against the careful reader in order, on frame
    /// text cut at every size and spoiled in every way: the same clip, warnings and
    /// errors (lines and columns), or the same failure.
    #[cfg(feature = "parallel")]
    #[test]
    fn pieces_in_parallel_read_as_the_careful_reader_does() {
        // The reference reads in order, without the block scanner.
        let run = |text: &[u8], options: ReadOptions, parallel: bool, scan: bool| {
            let mut p = Parser::new(text, options, 50);
            p.parallel_bytes = if parallel { 0 } else { usize::MAX };
            p.scan = scan;
            let bvh = p.run();
            (
                bvh.map(|b| (b.clip, b.warnings, b.declared_frames)),
                p.errors,
            )
        };
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let head = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\n";
        let spoilers: [&[u8]; 9] = [
            b"x", b"\n", b"\r", b"\r\n", b" ", b"1e5", b"-", b"\n\n", b"nan",
        ];
        for case in 0..400 {
            let frames = (next() % 40) as usize;
            let mut text = format!(
                "{head}Frames: {}\nFrame Time: 0.1\n",
                frames + (next() % 3) as usize
            );
            for f in 0..frames {
                let end = ["\n", "\r\n", "\r"][(case / 3) % 3];
                text += &format!("{} {}.5 -{}{end}", f, next() % 100, next() % 7);
            }
            let mut bytes = text.into_bytes();
            for _ in 0..(next() % 3) {
                let at = head.len() + (next() as usize % (bytes.len() - head.len()));
                let s = spoilers[(next() % spoilers.len() as u64) as usize];
                bytes.splice(at..at, s.iter().copied());
            }
            for options in [
                ReadOptions::default(),
                ReadOptions::lenient(),
                ReadOptions::strict(),
            ] {
                let reference = run(&bytes, options, false, false);
                for (parallel, scan) in [(true, true), (true, false), (false, true)] {
                    assert_eq!(
                        run(&bytes, options, parallel, scan),
                        reference,
                        "case {case}, parallel {parallel}, scan {scan}: {:?}",
                        String::from_utf8_lossy(&bytes)
                    );
                }
            }
        }
    }
}
