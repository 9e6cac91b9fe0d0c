//! Everything this crate assumes about the control port's bytes, in one place.
//!
//! RIEGL documents the *semantics* of the ASCII configuration port (TCP 20002: get a property,
//! set a property, execute a method; values as strings, string values in double quotes,
//! booleans `1`/`0`, vectors comma-separated; a reply carries a result, optional remark lines
//! and a status prompt `<...>`), but the exact byte framing is in the non-public scanner manual
//! (`shared/reference/riegl-vz400-rxp.md` §1.4, §9). The project therefore **assumes** the
//! following; when a real unit is captured, correct it here and nowhere else:
//!
//! | item | assumption |
//! |---|---|
//! | line terminator | CR LF on output; the reader accepts LF with or without a preceding CR |
//! | character set | printable ASCII plus TAB; any other byte rejects the line |
//! | line length | at most [`MAX_LINE_LEN`] bytes before the terminator |
//! | method call | `NAME(arg,arg,...)`, `NAME()` without arguments (the `.pat` file form) |
//! | property get | `NAME` alone on a line |
//! | property set | `NAME=value` |
//! | names | `A-Z`, `0-9`, `_`, starting with a letter |
//! | reply | zero or one result line, zero or more remark lines, then one status prompt line |
//! | remark line | starts with [`REMARK_PREFIX`] (`#`), the rest is the text |
//! | status prompt | a line `<text>`; it ends the reply |
//! | error status | a prompt whose text starts with [`ERROR_PREFIX`] (`ERR`), e.g. `<ERR unknown command>` |
//!
//! Leading and trailing blanks of a line are ignored by the reader.

use bytes::{Buf, BytesMut};

use crate::error::LineError;

/// Longest accepted line in bytes, terminator excluded.
pub const MAX_LINE_LEN: usize = 1024;
/// Terminator written after every line.
pub const LINE_END: &[u8] = b"\r\n";
/// First character of a remark ("comment") line inside a reply.
pub const REMARK_PREFIX: char = '#';
/// First characters of the text of a status prompt that reports a failed command.
pub const ERROR_PREFIX: &str = "ERR";

/// The syntactic form of one request line.
#[derive(Debug, Clone, PartialEq)]
pub enum RequestForm {
    /// `NAME` : read a property.
    Get,
    /// `NAME=value` : write a property; the raw value text (trimmed).
    Set(String),
    /// `NAME(args)` : execute a method; the raw argument texts (trimmed), empty for `NAME()`.
    Call(Vec<String>),
}

/// One request line split into name and form, before typing.
#[derive(Debug, Clone, PartialEq)]
pub struct RawRequest {
    /// Command or property name, e.g. `SCN_SET_RECT_FOV`.
    pub name: String,
    /// Get, set or call, with the raw argument texts.
    pub form: RequestForm,
}

/// One line of a reply, classified.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplyLine {
    /// The result of the command (raw value text).
    Result(String),
    /// A remark from the instrument (text without the prefix).
    Remark(String),
    /// The status prompt (text between `<` and `>`); it ends the reply.
    Prompt(String),
}

/// Splits a byte stream into lines: the line framer shared by both sides.
///
/// Lines longer than [`MAX_LINE_LEN`] are rejected once and the rest of the line is skipped up
/// to the next LF (resynchronisation on the terminator); bytes outside printable ASCII reject
/// their line. Every discarded byte is counted.
#[derive(Debug, Default, Clone)]
pub struct LineFramer {
    /// True while skipping the tail of an overlong line.
    skipping: bool,
    /// Bytes of the buffer already known to contain no LF (avoids rescanning).
    scanned: usize,
    stats: LineStats,
}

/// Counters of a [`LineFramer`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct LineStats {
    /// Lines delivered (blank lines are skipped and not counted).
    pub lines: u64,
    /// Bytes dropped: rejected lines and their terminators, and blank lines.
    pub discarded_bytes: u64,
    /// Lines rejected for exceeding [`MAX_LINE_LEN`].
    pub too_long: u64,
    /// Lines rejected for a byte outside printable ASCII.
    pub bad_byte: u64,
    /// Bytes of the lines delivered, their terminators included (with `discarded_bytes`: every
    /// byte taken from the buffers).
    pub line_bytes: u64,
}

impl LineFramer {
    /// A framer at the start of a stream.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn stats(&self) -> LineStats {
        self.stats
    }

    /// Takes the next complete line (terminator and surrounding blanks removed) out of `buf`.
    ///
    /// `Ok(None)`: need more bytes. An error costs only the offending line; call again to go on.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<String>, LineError> {
        loop {
            let lf = buf[self.scanned.min(buf.len())..]
                .iter()
                .position(|&b| b == b'\n')
                .map(|p| p + self.scanned);
            let Some(lf) = lf else {
                if self.skipping {
                    self.stats.discarded_bytes += buf.len() as u64;
                    buf.clear();
                    self.scanned = 0;
                    return Ok(None);
                }
                if buf.len() > MAX_LINE_LEN + 1 {
                    // +1: a CR may still be waiting for its LF.
                    let len = buf.len();
                    self.stats.discarded_bytes += len as u64;
                    self.stats.too_long += 1;
                    buf.clear();
                    self.scanned = 0;
                    self.skipping = true;
                    return Err(LineError::TooLong {
                        len,
                        max: MAX_LINE_LEN,
                    });
                }
                self.scanned = buf.len();
                return Ok(None);
            };
            self.scanned = 0;
            let line = buf.split_to(lf + 1);
            if self.skipping {
                self.skipping = false;
                self.stats.discarded_bytes += line.len() as u64;
                continue;
            }
            let body = match line[..lf].strip_suffix(b"\r") {
                Some(b) => b,
                None => &line[..lf],
            };
            if body.len() > MAX_LINE_LEN {
                self.stats.discarded_bytes += line.len() as u64;
                self.stats.too_long += 1;
                return Err(LineError::TooLong {
                    len: body.len(),
                    max: MAX_LINE_LEN,
                });
            }
            if let Some(pos) = body
                .iter()
                .position(|&b| !(b == b'\t' || (0x20..0x7f).contains(&b)))
            {
                self.stats.discarded_bytes += line.len() as u64;
                self.stats.bad_byte += 1;
                return Err(LineError::BadByte {
                    byte: body[pos],
                    column: pos,
                });
            }
            // Checked above: printable ASCII only, so this cannot fail.
            let text = String::from_utf8_lossy(body).trim().to_string();
            if text.is_empty() {
                self.stats.discarded_bytes += line.len() as u64;
                continue;
            }
            self.stats.lines += 1;
            self.stats.line_bytes += line.len() as u64;
            return Ok(Some(text));
        }
    }

    /// Called at end of stream: an unterminated tail is an error (and is dropped).
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<String>, LineError> {
        if let Some(line) = self.decode(buf)? {
            return Ok(Some(line));
        }
        if buf.is_empty() || self.skipping {
            self.skipping = false;
            return Ok(None);
        }
        let len = buf.len();
        self.stats.discarded_bytes += len as u64;
        buf.advance(len);
        self.scanned = 0;
        Err(LineError::Truncated { len })
    }
}

/// Appends one line and its terminator.
pub fn put_line(out: &mut BytesMut, text: &str) {
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(LINE_END);
}

/// The request line text (no terminator) for a raw request.
pub fn format_request(req: &RawRequest) -> String {
    match &req.form {
        RequestForm::Get => req.name.clone(),
        RequestForm::Set(v) => format!("{}={v}", req.name),
        RequestForm::Call(args) => format!("{}({})", req.name, args.join(",")),
    }
}

/// The reply line text (no terminator) for a classified reply line.
pub fn format_reply_line(line: &ReplyLine) -> String {
    match line {
        ReplyLine::Result(v) => v.clone(),
        ReplyLine::Remark(t) => format!("{REMARK_PREFIX}{t}"),
        ReplyLine::Prompt(t) => format!("<{t}>"),
    }
}

/// True when a prompt text reports a failed command.
pub fn prompt_is_error(text: &str) -> bool {
    text.starts_with(ERROR_PREFIX)
}

/// Classifies one reply line (already trimmed).
pub fn parse_reply_line(line: &str) -> ReplyLine {
    if let Some(inner) = line.strip_prefix('<').and_then(|l| l.strip_suffix('>')) {
        ReplyLine::Prompt(inner.trim().to_string())
    } else if let Some(rest) = line.strip_prefix(REMARK_PREFIX) {
        ReplyLine::Remark(rest.trim().to_string())
    } else {
        ReplyLine::Result(line.to_string())
    }
}

/// Splits one request line (already trimmed) into name and form.
pub fn parse_request(line: &str) -> Result<RawRequest, LineError> {
    let name_end = line
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(line.len());
    let name = &line[..name_end];
    let valid_name = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_');
    if !valid_name {
        return Err(LineError::Syntax {
            column: 0,
            line: line.to_string(),
        });
    }
    let rest = line[name_end..].trim_start();
    let form = if rest.is_empty() {
        RequestForm::Get
    } else if let Some(value) = rest.strip_prefix('=') {
        RequestForm::Set(value.trim().to_string())
    } else if let Some(inner) = rest.strip_prefix('(').and_then(|r| r.strip_suffix(')')) {
        let args = split_list(inner).map_err(|column| LineError::Syntax {
            column: name_end + 1 + column,
            line: line.to_string(),
        })?;
        RequestForm::Call(args)
    } else {
        return Err(LineError::Syntax {
            column: name_end,
            line: line.to_string(),
        });
    };
    Ok(RawRequest {
        name: name.to_string(),
        form,
    })
}

/// Splits a comma-separated list, keeping commas inside double-quoted strings; items are
/// trimmed. An empty or all-blank text is the empty list. Err(column) on an unclosed quote.
pub fn split_list(text: &str) -> Result<Vec<String>, usize> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut items = Vec::new();
    let mut current = String::new();
    let mut in_quote = false;
    let mut escaped = false;
    let mut quote_start = 0;
    for (i, c) in text.char_indices() {
        if in_quote {
            current.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_quote = false;
            }
        } else if c == ',' {
            items.push(current.trim().to_string());
            current.clear();
        } else {
            if c == '"' {
                in_quote = true;
                quote_start = i;
            }
            current.push(c);
        }
    }
    if in_quote {
        return Err(quote_start);
    }
    items.push(current.trim().to_string());
    Ok(items)
}

/// Writes a string value as the wire's double-quoted form (`"` and `\` escaped with `\`).
pub fn quote(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        if c == '"' || c == '\\' {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
    out
}

/// Reads a double-quoted value back; `None` if `text` is not one quoted string.
pub fn unquote(text: &str) -> Option<String> {
    let inner = text.strip_prefix('"')?.strip_suffix('"')?;
    let mut out = String::with_capacity(inner.len());
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        match c {
            '\\' => out.push(chars.next()?),
            '"' => return None,
            c => out.push(c),
        }
    }
    Some(out)
}

/// Writes a number the way the wire carries it: shortest decimal that reads back exactly
/// (`30`, `0.08`, `-12.5`).
pub fn format_number(x: f64) -> String {
    if x == 0.0 {
        // Avoid "-0".
        return "0".to_string();
    }
    format!("{x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_list_keeps_quoted_commas() {
        assert_eq!(
            split_list(r#" 1, "a,b" ,2.5"#).unwrap(),
            vec!["1", r#""a,b""#, "2.5"]
        );
        assert_eq!(split_list("  ").unwrap(), Vec::<String>::new());
        assert_eq!(split_list(r#"1,"open"#), Err(2));
    }

    #[test]
    fn quote_round_trips_escapes() {
        let s = r#"say "hi" \ bye"#;
        assert_eq!(unquote(&quote(s)).as_deref(), Some(s));
        assert_eq!(unquote(r#""a"b""#), None);
        assert_eq!(unquote("abc"), None);
    }

    #[test]
    fn numbers_are_shortest_exact() {
        assert_eq!(format_number(30.0), "30");
        assert_eq!(format_number(0.08), "0.08");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(-12.5), "-12.5");
    }
}
