//! `onesite decode poslv FILE`: what a POS LV sent, as JSON lines on stdout (one object per
//! frame), and a one-line summary on stderr (frames by ID, bytes discarded, checksum
//! failures).
//!
//! Inputs: a raw byte recording of a TCP port (`--raw`, the default: e.g. `nc POS 5602 > f`),
//! or a libpcap capture (`--pcap`): UDP datagrams go through the datagram decoder, TCP streams
//! are reassembled per direction before framing.

mod json;
mod pcap;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufReader, BufWriter, ErrorKind, Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use bytes::BytesMut;
use onesite_poslv::{DatagramDecoder, Frame, FrameError, FrameKind, Framer, FramerStats};

/// Arguments of `onesite decode poslv`.
#[derive(Debug, clap::Args)]
pub struct DecodePoslvArgs {
    /// The recording to decode.
    pub file: PathBuf,
    /// FILE is the raw byte stream of a TCP data or control port (the default).
    #[arg(long, conflicts_with = "pcap")]
    pub raw: bool,
    /// FILE is a pcap or pcapng capture (Ethernet, Linux SLL, loopback or raw IP; UDP and TCP).
    #[arg(long)]
    pub pcap: bool,
}

/// Rejected frames printed individually on stderr before only counting them.
const MAX_REPORTED_ERRORS: u64 = 20;

/// Runs `onesite decode poslv`.
pub fn run(args: DecodePoslvArgs) -> anyhow::Result<ExitCode> {
    use crate::sniff::{self, FileKind};
    let name = args.file.display().to_string();
    let accepted: &[FileKind] = if args.pcap {
        &[FileKind::Pcap, FileKind::PcapNg]
    } else {
        &[FileKind::PoslvStream]
    };
    let expected = if args.pcap {
        "a pcap or pcapng capture"
    } else {
        "a POS LV recording"
    };
    sniff::expect_file(&args.file, accepted, expected)?;
    let file = File::open(&args.file).with_context(|| format!("cannot open {name}"))?;
    let stdout = std::io::stdout();
    let mut out = Output::new(BufWriter::with_capacity(1 << 16, stdout.lock()));
    let bar =
        super::progress::FileProgress::of_file(&args.file, super::progress::stdout_redirected());
    let extra = if args.pcap {
        decode_pcap(file, &name, &mut out)?
    } else {
        decode_raw(file, &name, &mut out, &bar)?
    };
    bar.finish();
    out.flush()?;
    eprintln!("{}", out.summary(&name, &extra));
    if out.stats.frames == 0 {
        anyhow::bail!(
            "{name} holds no POS LV frame ({} bytes discarded)",
            out.stats.bytes_discarded
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn decode_raw(
    mut file: File,
    name: &str,
    out: &mut Output<impl Write>,
    bar: &super::progress::FileProgress,
) -> anyhow::Result<String> {
    let mut framer = Framer::new();
    let mut buf = BytesMut::with_capacity(1 << 16);
    let mut chunk = vec![0u8; 1 << 16];
    loop {
        let n = match file.read(&mut chunk) {
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot read {name}")),
        };
        if n == 0 {
            break;
        }
        bar.add(n as u64);
        buf.extend_from_slice(&chunk[..n]);
        if !out.drain(None, || framer.decode(&mut buf))? {
            break;
        }
    }
    out.drain(None, || framer.decode_eof(&mut buf))?;
    out.add_stats(framer.stats());
    Ok(String::new())
}

fn decode_pcap(file: File, name: &str, out: &mut Output<impl Write>) -> anyhow::Result<String> {
    let capture = pcap::read_capture(BufReader::new(file), name)?;
    let mut decoder = DatagramDecoder::new();
    'datagrams: for d in &capture.datagrams {
        for event in decoder.decode(&d.payload) {
            match event {
                Ok(frame) => {
                    if !out.emit(&frame, Some(&d.flow))? {
                        break 'datagrams;
                    }
                }
                Err(e) => out.reject(&e),
            }
        }
    }
    out.add_stats(decoder.stats());
    let mut missing = 0;
    for stream in &capture.tcp_streams {
        missing += stream.missing_bytes;
        let mut framer = Framer::new();
        let mut buf = BytesMut::from(&stream.bytes[..]);
        out.drain(Some(&stream.flow), || framer.decode_eof(&mut buf))?;
        out.add_stats(framer.stats());
    }
    Ok(format!(
        "; pcap: {} packets, {} UDP datagrams, {} TCP streams ({missing} bytes missing), {} other \
         packets skipped{}",
        capture.packets,
        capture.datagrams.len(),
        capture.tcp_streams.len(),
        capture.skipped_packets,
        if capture.truncated {
            ", file ends inside a packet"
        } else {
            ""
        },
    ))
}

/// The JSON-lines writer and the running counts behind the summary.
struct Output<W: Write> {
    out: W,
    by_id: BTreeMap<(FrameKind, u16), u64>,
    stats: FramerStats,
    reported: u64,
    closed: bool,
}

impl<W: Write> Output<W> {
    fn new(out: W) -> Self {
        Output {
            out,
            by_id: BTreeMap::new(),
            stats: FramerStats::default(),
            reported: 0,
            closed: false,
        }
    }

    /// Calls `next` until it needs more input, writing frames and reporting rejected ones;
    /// `false` once stdout is closed.
    fn drain(
        &mut self,
        flow: Option<&str>,
        mut next: impl FnMut() -> Result<Option<Frame>, FrameError>,
    ) -> anyhow::Result<bool> {
        loop {
            match next() {
                Ok(Some(frame)) => {
                    if !self.emit(&frame, flow)? {
                        return Ok(false);
                    }
                }
                Ok(None) => return Ok(true),
                Err(e) => self.reject(&e),
            }
        }
    }

    fn reject(&mut self, error: &FrameError) {
        self.reported += 1;
        if self.reported <= MAX_REPORTED_ERRORS {
            eprintln!("decode poslv: rejected {error}");
        } else if self.reported == MAX_REPORTED_ERRORS + 1 {
            eprintln!("decode poslv: further rejected frames are only counted");
        }
    }

    /// Writes one JSON line; `false` once stdout is closed (e.g. `| head`).
    fn emit(&mut self, frame: &Frame, flow: Option<&str>) -> anyhow::Result<bool> {
        if self.closed {
            return Ok(false);
        }
        *self
            .by_id
            .entry((frame.kind(), frame.raw_id()))
            .or_default() += 1;
        let written = serde_json::to_writer(&mut self.out, &json::frame_to_json(frame, flow))
            .map_err(std::io::Error::from)
            .and_then(|()| self.out.write_all(b"\n"));
        match written {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == ErrorKind::BrokenPipe => {
                self.closed = true;
                Ok(false)
            }
            Err(e) => Err(e).context("cannot write to stdout"),
        }
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        match self.out.flush() {
            Err(e) if e.kind() != ErrorKind::BrokenPipe => Err(e).context("cannot write to stdout"),
            _ => Ok(()),
        }
    }

    fn add_stats(&mut self, s: &FramerStats) {
        let t = &mut self.stats;
        t.frames += s.frames;
        t.groups += s.groups;
        t.messages += s.messages;
        t.unknown += s.unknown;
        t.bytes_accepted += s.bytes_accepted;
        t.bytes_discarded += s.bytes_discarded;
        let (r, q) = (&mut t.rejected, &s.rejected);
        r.length_too_large += q.length_too_large;
        r.bad_length += q.bad_length;
        r.bad_terminator += q.bad_terminator;
        r.bad_checksum += q.bad_checksum;
        r.malformed += q.malformed;
        r.truncated += q.truncated;
    }

    fn summary(&self, name: &str, extra: &str) -> String {
        let s = &self.stats;
        let list = |kind| {
            let mut text = String::new();
            for ((k, id), n) in &self.by_id {
                if *k == kind {
                    let _ = write!(text, " {id}={n}");
                }
            }
            if text.is_empty() {
                " none".to_owned()
            } else {
                text
            }
        };
        let r = &s.rejected;
        format!(
            "decode poslv: {name}: {} frames ({} groups, {} messages, {} unknown IDs); groups{}; \
             messages{}; {} bytes discarded; {} checksum failures; {} other rejected frames \
             (length {}, terminator {}, malformed {}, truncated {}){extra}",
            s.frames,
            s.groups,
            s.messages,
            s.unknown,
            list(FrameKind::Group),
            list(FrameKind::Message),
            s.bytes_discarded,
            r.bad_checksum,
            r.total() - r.bad_checksum,
            r.length_too_large + r.bad_length,
            r.bad_terminator,
            r.malformed,
            r.truncated,
        )
    }
}
