//! The two ends of the control port: the client (daemon) encodes requests and decodes replies;
//! the server (scanner simulator) decodes requests and encodes replies. Both are sans-IO:
//! feed received bytes in a `BytesMut`, get typed values out; encoders append to a `BytesMut`.

use std::collections::VecDeque;

use bytes::BytesMut;

use crate::error::{ReplyError, RequestError};
use crate::reply::{Answer, Reply};
use crate::request::Request;
use crate::wire::{self, LineFramer, LineStats, ReplyLine};

/// Most lines (result + remarks) accepted in one reply before its prompt.
pub const MAX_REPLY_LINES: usize = 256;
/// Most requests sent with [`ClientCodec::send`] still waiting for their reply.
pub const MAX_PENDING: usize = 64;

/// A request and what its reply meant (from [`ClientCodec::decode_exchange`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Exchange {
    /// The request the reply answers (`None`: a reply nobody asked for, e.g. a greeting
    /// prompt on connect).
    pub request: Option<Request>,
    /// The reply (`None` when it was spoiled by a bad line).
    pub reply: Option<Reply>,
    /// The typed meaning of the reply for the request, or why there is none.
    pub answer: Result<Answer, ReplyError>,
}

/// [`ClientCodec::send`] refused a request: too many are waiting for replies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{pending} requests already wait for their reply (cap {max})")]
pub struct PendingFull {
    /// Requests waiting.
    pub pending: usize,
    /// The cap, [`MAX_PENDING`].
    pub max: usize,
}

/// Client side: requests out, replies in.
#[derive(Debug, Default, Clone)]
pub struct ClientCodec {
    framer: LineFramer,
    partial: Option<Reply>,
    lines_in_partial: usize,
    poisoned: Option<ReplyError>,
    pending: VecDeque<Request>,
    stats: ClientStats,
}

/// Counters of a [`ClientCodec`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct ClientStats {
    /// Requests encoded.
    pub requests: u64,
    /// Whole replies delivered.
    pub replies: u64,
    /// Replies dropped because a line in them was bad or they broke the reply shape.
    pub rejected_replies: u64,
}

impl ClientCodec {
    /// A client at the start of a connection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters of the codec.
    pub fn stats(&self) -> ClientStats {
        self.stats
    }

    /// Counters of the line framer under it.
    pub fn line_stats(&self) -> LineStats {
        self.framer.stats()
    }

    /// Appends the request line (with terminator) to `out`.
    pub fn encode_request(&mut self, request: &Request, out: &mut BytesMut) {
        self.stats.requests += 1;
        wire::put_line(out, &sanitize(&wire::format_request(&request.to_raw())));
    }

    /// Encodes `request` and remembers it, so that [`ClientCodec::decode_exchange`] pairs it
    /// with its reply (replies come in request order).
    pub fn send(&mut self, request: Request, out: &mut BytesMut) -> Result<(), PendingFull> {
        if self.pending.len() >= MAX_PENDING {
            return Err(PendingFull {
                pending: self.pending.len(),
                max: MAX_PENDING,
            });
        }
        self.encode_request(&request, out);
        self.pending.push_back(request);
        Ok(())
    }

    /// Requests sent with [`ClientCodec::send`] still waiting for their reply.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The next reply paired with the oldest request sent with [`ClientCodec::send`], and its
    /// typed answer. `None`: need more bytes. A spoiled reply still consumes its request.
    pub fn decode_exchange(&mut self, buf: &mut BytesMut) -> Option<Exchange> {
        let decoded = self.decode_reply(buf);
        let (reply, answer_of) = match decoded {
            Ok(None) => return None,
            Ok(Some(reply)) => (Some(reply), None),
            Err(e) => (None, Some(e)),
        };
        let request = self.pending.pop_front();
        let answer = match (&request, &reply, answer_of) {
            (_, _, Some(e)) => Err(e),
            (Some(req), Some(r), None) => req.answer(r),
            (None, Some(r), None) => Ok(Answer::Raw(r.result.clone())),
            (_, None, None) => Ok(Answer::Done),
        };
        Some(Exchange {
            request,
            reply,
            answer,
        })
    }

    /// Takes the next whole reply out of `buf`. `Ok(None)`: need more bytes.
    ///
    /// A bad line inside a reply spoils that reply only: the error is returned when its prompt
    /// arrives, so replies stay paired with requests.
    pub fn decode_reply(&mut self, buf: &mut BytesMut) -> Result<Option<Reply>, ReplyError> {
        loop {
            let line = match self.framer.decode(buf) {
                Ok(Some(line)) => line,
                Ok(None) => return Ok(None),
                Err(e) => {
                    self.poison(e.into());
                    continue;
                }
            };
            let partial = self.partial.get_or_insert_with(|| Reply {
                result: None,
                remarks: Vec::new(),
                prompt: String::new(),
            });
            match wire::parse_reply_line(&line) {
                ReplyLine::Prompt(text) => {
                    let mut reply = self.partial.take().unwrap_or_else(|| Reply::ok(None));
                    reply.prompt = text;
                    self.lines_in_partial = 0;
                    if let Some(err) = self.poisoned.take() {
                        self.stats.rejected_replies += 1;
                        return Err(err);
                    }
                    self.stats.replies += 1;
                    return Ok(Some(reply));
                }
                other => {
                    self.lines_in_partial += 1;
                    if self.lines_in_partial > MAX_REPLY_LINES {
                        // Keep only the first error; drop the lines to bound memory.
                        partial.remarks.clear();
                        self.poison(ReplyError::TooManyLines {
                            max: MAX_REPLY_LINES,
                        });
                        continue;
                    }
                    match other {
                        ReplyLine::Result(v) if partial.result.is_none() => {
                            partial.result = Some(v);
                        }
                        ReplyLine::Result(v) => {
                            self.poison(ReplyError::ExtraResult { line: v });
                        }
                        ReplyLine::Remark(t) => partial.remarks.push(t),
                        ReplyLine::Prompt(_) => {}
                    }
                }
            }
        }
    }

    /// At end of stream: a final prompt without terminator still ends its reply; a reply
    /// without its prompt is an error.
    pub fn decode_reply_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Reply>, ReplyError> {
        if let Some(r) = self.decode_reply(buf)? {
            return Ok(Some(r));
        }
        if !buf.is_empty() {
            buf.extend_from_slice(b"\n");
            if let Some(r) = self.decode_reply(buf)? {
                return Ok(Some(r));
            }
        }
        let lines = std::mem::take(&mut self.lines_in_partial);
        let poisoned = self.poisoned.take();
        if self.partial.take().is_none() {
            return Ok(None);
        }
        self.stats.rejected_replies += 1;
        Err(poisoned.unwrap_or(ReplyError::MissingPrompt { lines }))
    }

    fn poison(&mut self, err: ReplyError) {
        if self.poisoned.is_none() {
            self.poisoned = Some(err);
        }
        self.partial.get_or_insert_with(|| Reply::ok(None));
    }
}

/// Server side (the simulator): requests in, replies out.
#[derive(Debug, Default, Clone)]
pub struct ServerCodec {
    framer: LineFramer,
    stats: ServerStats,
}

/// Counters of a [`ServerCodec`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct ServerStats {
    /// Requests decoded (including [`Request::Other`]).
    pub requests: u64,
    /// Request lines rejected (framing, syntax or argument errors).
    pub rejected_lines: u64,
    /// Replies encoded.
    pub replies: u64,
}

impl ServerCodec {
    /// A server at the start of a connection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters of the codec.
    pub fn stats(&self) -> ServerStats {
        self.stats
    }

    /// Counters of the line framer under it.
    pub fn line_stats(&self) -> LineStats {
        self.framer.stats()
    }

    /// Takes the next request out of `buf`. `Ok(None)`: need more bytes. An error costs that
    /// line only (the server should answer it with [`Reply::error`]).
    pub fn decode_request(&mut self, buf: &mut BytesMut) -> Result<Option<Request>, RequestError> {
        let result = self
            .framer
            .decode(buf)
            .map_err(RequestError::from)
            .and_then(|line| {
                line.map(|l| {
                    wire::parse_request(&l)
                        .map_err(RequestError::from)
                        .and_then(Request::from_raw)
                })
                .transpose()
            });
        match &result {
            Ok(Some(_)) => self.stats.requests += 1,
            Ok(None) => {}
            Err(_) => self.stats.rejected_lines += 1,
        }
        result
    }

    /// Appends the reply lines (each with its terminator) to `out`. Characters that the line
    /// framing cannot carry (control characters, non-ASCII) are replaced by `?`.
    pub fn encode_reply(&mut self, reply: &Reply, out: &mut BytesMut) {
        self.stats.replies += 1;
        for line in reply.lines() {
            wire::put_line(out, &sanitize(&wire::format_reply_line(&line)));
        }
    }
}

/// Replaces anything outside printable ASCII by `?` so a line can never break the framing.
fn sanitize(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c == '\t' || (' '..='~').contains(&c) {
                c
            } else {
                '?'
            }
        })
        .collect()
}
