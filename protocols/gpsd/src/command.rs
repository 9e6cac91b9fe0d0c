//! Client requests: the `?WATCH=` encoder a client sends, and the server side (the simulator):
//! a framer for requests (`?NAME;` or `?NAME={json};`, at most [`MAX_COMMAND_LEN`] bytes) and
//! their parser.

use bytes::BytesMut;

use crate::report::Watch;

/// Longest request line gpsd accepts, bytes (gpsd_json(5): 80 characters).
pub const MAX_COMMAND_LEN: usize = 80;

/// `?WATCH={...};` with a LF, the members of `watch` that are set.
pub fn encode_watch(watch: &Watch) -> String {
    let body = serde_json::to_string(watch).unwrap_or_else(|_| "{}".into());
    format!("?WATCH={body};\n")
}

/// A parsed request.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Command {
    /// `?WATCH;` (a query: `None`) or `?WATCH={...};`.
    Watch(Option<Watch>),
    /// `?VERSION;`.
    Version,
    /// `?DEVICES;`.
    Devices,
    /// `?POLL;`.
    Poll,
    /// Any other request, by name (gpsd answers with an `ERROR`).
    Other {
        /// The name after `?`.
        name: String,
    },
}

/// Why a request was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandError {
    /// The request is longer than [`MAX_COMMAND_LEN`].
    #[error("request longer than {max} bytes ({dropped} bytes dropped)")]
    TooLong {
        /// The cap.
        max: usize,
        /// Bytes dropped.
        dropped: usize,
    },
    /// Not `?NAME` or `?NAME=` followed by a JSON object.
    #[error("request {text:?} is not ?NAME; or ?NAME={{json}};")]
    Syntax {
        /// The request as received (lossy UTF-8).
        text: String,
    },
    /// The `?WATCH=` object is not a watch policy.
    #[error("?WATCH object refused: {message}")]
    Watch {
        /// serde_json's message.
        message: String,
    },
}

/// Splits a client's byte stream into requests: from `?` up to `;` or a line end. Bytes
/// before a `?` are discarded and counted.
#[derive(Debug, Clone, Default)]
pub struct CommandFramer {
    garbage_bytes: u64,
}

impl CommandFramer {
    /// A framer at the start of a connection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes discarded outside requests (not counting whitespace).
    pub fn garbage_bytes(&self) -> u64 {
        self.garbage_bytes
    }

    /// The next request text (from `?`, without the terminator): `Ok(None)` needs more.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<String>, CommandError> {
        let skip = buf.iter().position(|&b| b == b'?').unwrap_or(buf.len());
        self.garbage_bytes += buf[..skip]
            .iter()
            .filter(|b| !b.is_ascii_whitespace())
            .count() as u64;
        let _ = buf.split_to(skip);
        let limit = buf.len().min(MAX_COMMAND_LEN + 1);
        match buf[..limit]
            .iter()
            .position(|&b| matches!(b, b';' | b'\n' | b'\r'))
        {
            Some(end) => {
                let text = buf.split_to(end + 1);
                Ok(Some(String::from_utf8_lossy(&text[..end]).into_owned()))
            }
            None if buf.len() > MAX_COMMAND_LEN => {
                let _ = buf.split_to(MAX_COMMAND_LEN + 1);
                Err(CommandError::TooLong {
                    max: MAX_COMMAND_LEN,
                    dropped: MAX_COMMAND_LEN + 1,
                })
            }
            None => Ok(None),
        }
    }
}

/// Parses one request as framed by [`CommandFramer`] (`?NAME` or `?NAME={json}`).
pub fn parse_command(text: &str) -> Result<Command, CommandError> {
    let syntax = || CommandError::Syntax {
        text: text.to_owned(),
    };
    let rest = text.trim().strip_prefix('?').ok_or_else(syntax)?;
    let (name, body) = match rest.split_once('=') {
        Some((n, b)) => (n, Some(b)),
        None => (rest, None),
    };
    if name.is_empty() || !name.bytes().all(|b| b.is_ascii_uppercase()) {
        return Err(syntax());
    }
    match (name, body) {
        ("WATCH", None) => Ok(Command::Watch(None)),
        ("WATCH", Some(b)) => serde_json::from_str::<Watch>(b)
            .map(|w| Command::Watch(Some(w)))
            .map_err(|e| CommandError::Watch {
                message: e.to_string(),
            }),
        ("VERSION", _) => Ok(Command::Version),
        ("DEVICES", _) => Ok(Command::Devices),
        ("POLL", _) => Ok(Command::Poll),
        (n, _) => Ok(Command::Other { name: n.to_owned() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_daemons_watch_request_fits_gpsds_limit() {
        let w = Watch {
            enable: Some(true),
            json: Some(true),
            pps: Some(true),
            ..Watch::default()
        };
        let text = encode_watch(&w);
        assert_eq!(
            text,
            "?WATCH={\"enable\":true,\"json\":true,\"pps\":true};\n"
        );
        assert!(text.len() <= MAX_COMMAND_LEN);
        let mut f = CommandFramer::new();
        let mut buf = BytesMut::from(text.as_bytes());
        let framed = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(parse_command(&framed), Ok(Command::Watch(Some(w))));
        assert_eq!(f.decode(&mut buf), Ok(None));
    }

    #[test]
    fn queries_garbage_and_an_overlong_request() {
        let mut f = CommandFramer::new();
        let mut buf = BytesMut::from(&b"xy?VERSION;?WATCH;"[..]);
        let a = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(parse_command(&a), Ok(Command::Version));
        let b = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(parse_command(&b), Ok(Command::Watch(None)));
        assert_eq!(f.garbage_bytes(), 2);
        let mut long = BytesMut::from(format!("?{}", "A".repeat(100)).as_bytes());
        assert!(matches!(
            f.decode(&mut long),
            Err(CommandError::TooLong { .. })
        ));
        assert!(parse_command("?watch;").is_err());
    }
}
