//! Typed errors of the control-port codec. Each costs one line (or one reply), never the stream.

/// A line could not be taken from the byte stream or split into its parts.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LineError {
    /// The line exceeds the length cap; its bytes up to the next LF are dropped.
    #[error("line of {len} bytes exceeds the cap of {max} bytes")]
    TooLong {
        /// Bytes seen so far in the line (at least `max + 1`).
        len: usize,
        /// The cap, [`crate::wire::MAX_LINE_LEN`].
        max: usize,
    },
    /// A byte outside printable ASCII (and TAB).
    #[error("byte 0x{byte:02x} at column {column} is not printable ASCII")]
    BadByte {
        /// The offending byte.
        byte: u8,
        /// Its position in the line (0-based).
        column: usize,
    },
    /// The stream ended inside a line.
    #[error("stream ended inside a line ({len} bytes without terminator)")]
    Truncated {
        /// Bytes of the unterminated tail (dropped).
        len: usize,
    },
    /// The line is not `NAME`, `NAME=value` or `NAME(args)`.
    #[error("syntax error at column {column} in {line:?}")]
    Syntax {
        /// Position of the first unexpected character (0-based).
        column: usize,
        /// The whole line.
        line: String,
    },
}

/// A request line was well framed but does not fit the command it names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RequestError {
    /// The line itself was rejected.
    #[error(transparent)]
    Line(#[from] LineError),
    /// Known name used in a form it does not support (e.g. setting a read-only property).
    #[error("{name} does not support {form}")]
    WrongForm {
        /// The command or property name.
        name: String,
        /// `get`, `set` or `call`.
        form: &'static str,
    },
    /// Wrong number of arguments for a method.
    #[error("{name} takes {expected} arguments, found {found}")]
    ArgCount {
        /// The method name.
        name: String,
        /// What the method takes (e.g. `6` or `3 or 4`).
        expected: &'static str,
        /// How many were given.
        found: usize,
    },
    /// An argument or property value does not parse as its type.
    #[error("{name}: argument {index} {text:?} is not {expected}")]
    BadValue {
        /// The command or property name.
        name: String,
        /// 0-based argument index (0 for a property value).
        index: usize,
        /// The raw text.
        text: String,
        /// What was expected (`a number`, `0 or 1`, `a quoted string` ...).
        expected: &'static str,
    },
}

/// A reply was well framed but its result does not fit the request it answers.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ReplyError {
    /// The instrument reported a failure in its status prompt.
    #[error("instrument reported failure: <{prompt}>")]
    Failed {
        /// The prompt text.
        prompt: String,
    },
    /// A result was expected and none came.
    #[error("{request} expects a result, the reply has none")]
    MissingResult {
        /// The request name.
        request: &'static str,
    },
    /// The result text does not parse as the request's result type.
    #[error("{request}: result {text:?} is not {expected}")]
    BadResult {
        /// The request name.
        request: &'static str,
        /// The raw result text.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The reply exceeded the remark-line cap and was dropped.
    #[error("reply has more than {max} lines before its prompt")]
    TooManyLines {
        /// The cap, [`crate::codec::MAX_REPLY_LINES`].
        max: usize,
    },
    /// A second result line arrived before the prompt.
    #[error("second result line {line:?} before the prompt")]
    ExtraResult {
        /// The extra line.
        line: String,
    },
    /// The stream ended before the reply's prompt.
    #[error("stream ended after {lines} lines of a reply, before its prompt")]
    MissingPrompt {
        /// Result and remark lines received.
        lines: usize,
    },
    /// The line framer rejected a line of the reply (the reply is dropped).
    #[error(transparent)]
    Line(#[from] LineError),
}
