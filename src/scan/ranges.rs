//! One RXP file decoded in byte ranges on several threads, with the result one decoder gives
//! over the whole file.
//!
//! Range k > 0 has a decoder of its own. It decodes the file's first bytes (header, units,
//! device geometry), resumes at the range's nominal start ([`ScanDecoder::resume_at`]), and
//! decodes on without output until its clock model has taken [`RangePlan::warmup_pulses`]
//! pulses: the *warm-up*. Where that read ended is the range's *cut*; range k - 1 decodes up to
//! it (the warm-up's bytes are decoded twice).
//!
//! When every range is done they are joined in order. A range is taken only when the decoder
//! of the range before it, stopped at the cut, has the same [`ScanDecoder::continuation`] as
//! the range's own decoder there: the same later bytes then give the same echoes and events,
//! and the statistics are joined ([`ScanDecoder::join_earlier`]). Otherwise the earlier decoder
//! decodes the rest of the file itself. Either way the sink and statistics are those of one
//! decoder over the whole file; the ranges only make them sooner.
//!
//! What the sinks get differs in one respect: echoes of a later range carry running counts
//! ([`crate::timetag::TimeTag::ticks`], `internal_s`, [`onesite_rxp::Echo::shot_index`],
//! `internal_time_s`) counted from its own decoder's start, which may differ from the whole
//! stream's by whole counter periods and shots. A [`RangeSink`] must not use them.

use std::fs::File;
use std::io::{self, ErrorKind};
use std::os::unix::fs::FileExt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex};

use crate::scan::feed::SliceFeeder;
use crate::scan::{ScanConfig, ScanDecoder, ScanSink, TaggedEcho};

/// A [`ScanSink`] that one range of a file can fill on its own thread, joined with the next
/// range's afterwards. It must not use the running counts of the echoes (module
/// documentation).
pub trait RangeSink: ScanSink + Send {
    /// Called once on the sink of a later range before its first echo, with the range's
    /// decoder where the range begins (its counters include what it decoded before).
    fn begin(&mut self, decoder: &ScanDecoder);
    /// Appends what the sink of the next range collected: the result is what one sink
    /// offered both ranges in turn would hold.
    fn append(&mut self, later: Self);
}

/// Most ranges decoded at once.
pub const MAX_RANGES: usize = 8;

/// How a file is cut into ranges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RangePlan {
    /// Ranges decoded at once (1: one decoder, no thread).
    pub ranges: usize,
    /// Read size, bytes.
    pub read_bytes: usize,
    /// Bytes at the start of the file a later range decodes first (header, units, geometry).
    pub prefix_bytes: u64,
    /// Pulses (accepted or re-anchored) a later range's clock model takes before its cut.
    pub warmup_pulses: u64,
    /// Most bytes a later range warms up on; one that has not met its pulses by then (or by
    /// the next range's start) is left to the range before it.
    pub max_warmup_bytes: u64,
    /// Smallest range, bytes: a smaller file is cut into fewer ranges.
    pub min_range_bytes: u64,
}

impl RangePlan {
    /// One range per CPU of this machine (at most [`MAX_RANGES`]), 4 MiB reads, ranges of at
    /// least 16 MiB (a stream warms up on a few MiB: three pulses are 3-7 MiB of a VZ-400's
    /// plain shots).
    pub fn for_this_machine() -> Self {
        Self::with_threads(0)
    }

    /// [`RangePlan::for_this_machine`] with `threads` ranges (0: one per CPU; at most
    /// [`MAX_RANGES`]).
    pub fn with_threads(threads: usize) -> Self {
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let ranges = if threads == 0 { cpus } else { threads };
        Self {
            ranges: ranges.clamp(1, MAX_RANGES),
            read_bytes: 4 << 20,
            prefix_bytes: 1 << 20,
            warmup_pulses: 3,
            max_warmup_bytes: 64 << 20,
            min_range_bytes: 16 << 20,
        }
    }

    /// Nominal starts of the ranges of a `len`-byte file (the first is 0).
    fn starts(&self, len: u64) -> Vec<u64> {
        let by_size = (len / self.min_range_bytes.max(1)).max(1);
        let n = (self.ranges.clamp(1, MAX_RANGES) as u64).min(by_size);
        (0..n).map(|k| len / n * k).collect()
    }
}

/// What [`decode_ranges`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RangeReport {
    /// Ranges the file was cut into.
    pub planned: usize,
    /// Later ranges whose warm-up met its pulses (the others were left to the range before).
    pub warmed: usize,
    /// Later ranges joined to the ones before.
    pub joined: usize,
    /// Byte offset from which one decoder decoded the rest of the file, a range there not
    /// having joined.
    pub rejoined_at: Option<u64>,
    /// Bytes of the file decoded (its length when it was opened, or less or more when it
    /// changed while read).
    pub bytes: u64,
    /// Where the later ranges that warmed up began, byte offsets.
    pub cuts: Vec<u64>,
}

/// Decodes `file`, `len` bytes long when opened (read with positioned reads, so `file`'s own
/// offset is not used; the last range reads on to the end, should the file have grown), in
/// the ranges of `plan`, each into a sink made by `make_sink`; `progress` gets the
/// bytes decoded so far (all ranges). Returns the decoder, with the statistics of the whole
/// file, and the joined sink. A read error ends it.
pub fn decode_ranges<S: RangeSink>(
    file: &File,
    len: u64,
    config: ScanConfig,
    plan: &RangePlan,
    make_sink: impl Fn() -> S + Sync,
    progress: impl Fn(u64) + Sync,
) -> io::Result<(ScanDecoder, S, RangeReport)> {
    let starts = plan.starts(len);
    let cuts = Cuts::new(starts.len());
    let done = AtomicU64::new(0);
    let reader = Reader {
        file,
        len,
        read_bytes: plan.read_bytes.max(4096),
        done: &done,
        progress: &progress,
    };
    let results: Vec<io::Result<Option<Range<S>>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..starts.len())
            .map(|k| {
                let (reader, cuts, starts, make_sink) = (&reader, &cuts, &starts, &make_sink);
                scope.spawn(move || {
                    // However the range ends (an error, a panic), nobody waits for its cut.
                    let _given_up = GiveUpOnExit { cuts, k };
                    run_range(k, starts, plan, config, reader, cuts, make_sink)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut report = RangeReport {
        planned: starts.len(),
        ..RangeReport::default()
    };
    let mut ranges = Vec::with_capacity(results.len());
    for r in results {
        if let Some(range) = r? {
            ranges.push(range);
        }
    }
    let mut ranges = ranges.into_iter();
    let Some(first) = ranges.next() else {
        return Err(io::Error::other("the first range gave no result"));
    };
    let (mut decoder, mut sink, mut end) = (first.decoder, first.sink, first.end);
    report.warmed = ranges.len();
    report.cuts = ranges.as_slice().iter().map(|r| r.cut).collect();
    for later in ranges {
        let Some(base) = later.base else { continue };
        let fits = end == later.cut
            && decoder.framer().stream_offset() == base.framer().stream_offset()
            && decoder.continuation() == base.continuation();
        let mut taken = later.decoder;
        if fits && taken.join_earlier(&decoder, &base) {
            sink.append(later.sink);
            decoder = taken;
            end = later.end;
            report.joined += 1;
        } else {
            let from = decoder.framer().stream_offset();
            if tracing::enabled!(tracing::Level::DEBUG) {
                let (a, b) = (decoder.continuation(), base.continuation());
                let differs = a.lines().zip(b.lines()).find(|(x, y)| x != y);
                tracing::debug!(from, cut = later.cut, ?differs, "a byte range did not join");
            }
            report.rejoined_at = Some(from);
            let (mut feeder, mut buf) = (SliceFeeder::new(), Vec::new());
            end = reader.decode(
                &mut buf,
                &mut decoder,
                &mut feeder,
                &mut sink,
                from,
                u64::MAX,
            )?;
            decode_end(&mut decoder, &mut feeder, &mut sink);
            break;
        }
    }
    report.bytes = end;
    Ok((decoder, sink, report))
}

/// What one range thread made.
struct Range<S> {
    /// Its decoder, stopped at `end`.
    decoder: ScanDecoder,
    /// A later range's decoder at its cut (`None` for the first).
    base: Option<ScanDecoder>,
    sink: S,
    /// Where its own bytes begin (0 for the first range).
    cut: u64,
    /// Where they end: the next joined range's cut, or the file's end.
    end: u64,
}

fn run_range<S: RangeSink>(
    k: usize,
    starts: &[u64],
    plan: &RangePlan,
    config: ScanConfig,
    reader: &Reader<'_>,
    cuts: &Cuts,
    make_sink: impl Fn() -> S,
) -> io::Result<Option<Range<S>>> {
    let next_start = starts.get(k + 1).copied().unwrap_or(reader.len);
    let mut buf = Vec::new();
    let mut decoder = ScanDecoder::new(config);
    let mut feeder = SliceFeeder::new();
    let (cut, base) = if k == 0 {
        (0, None)
    } else {
        let start = starts[k];
        let prefix = plan.prefix_bytes.min(start);
        reader.read_quietly(&mut buf, &mut decoder, &mut feeder, 0, prefix)?;
        decoder.resume_at(start);
        feeder = SliceFeeder::new();
        // Pulses taken since the jump (a `header` restarts the count with the tagger).
        let pulses = |d: &ScanDecoder| {
            let c = d.tagger().clock().stats();
            (d.tagger_resets(), c.accepted + c.reanchored)
        };
        let before = pulses(&decoder);
        let taken = |d: &ScanDecoder| match pulses(d) {
            (resets, n) if resets == before.0 => n - before.1,
            (_, n) => n,
        };
        let limit = start.saturating_add(plan.max_warmup_bytes).min(next_start);
        let mut pos = start;
        loop {
            // Each `return Ok(None)` gives the range up (`GiveUpOnExit`): the range before
            // decodes its bytes.
            if pos >= limit {
                return Ok(None);
            }
            let n = (limit - pos).min(reader.read_bytes as u64);
            let to = pos + n;
            pos = reader.read_quietly(&mut buf, &mut decoder, &mut feeder, pos, to)?;
            if pos < to {
                // The file is shorter now: the range before reads to its end.
                return Ok(None);
            }
            if taken(&decoder) >= plan.warmup_pulses {
                if pos >= reader.len {
                    // Warm only at the end of the file: nothing is left for this range.
                    return Ok(None);
                }
                break;
            }
        }
        cuts.set(k, Cut::At(pos));
        (pos, Some(decoder.clone()))
    };
    let mut sink = make_sink();
    if base.is_some() {
        sink.begin(&decoder);
    }
    let mut pos = cut;
    let (end, eof) = loop {
        let (limit, last) = match cuts.end_known(k, reader.len) {
            Some(end) => (end, true),
            None if pos < next_start => (next_start, false),
            None => (cuts.wait_end(k, reader.len), true),
        };
        if last && limit >= reader.len {
            // The last range reads on to the file's end, as one decoder does (a file being
            // written is longer now).
            let end = reader.decode(
                &mut buf,
                &mut decoder,
                &mut feeder,
                &mut sink,
                pos,
                u64::MAX,
            )?;
            break (end, true);
        }
        if last && pos >= limit {
            break (limit, false);
        }
        let n = (limit - pos).min(reader.read_bytes as u64);
        let to = pos + n;
        pos = reader.decode(&mut buf, &mut decoder, &mut feeder, &mut sink, pos, to)?;
        if pos < to {
            // The file ended early (shortened while read): that is its end.
            break (pos, true);
        }
    };
    if eof {
        decode_end(&mut decoder, &mut feeder, &mut sink);
    }
    Ok(Some(Range {
        decoder,
        base,
        sink,
        cut,
        end,
    }))
}

/// The end of the stream: what the feeder kept is decoded as the last bytes.
fn decode_end<S: ScanSink>(decoder: &mut ScanDecoder, feeder: &mut SliceFeeder, sink: &mut S) {
    feeder.finish(|data| {
        let mut pos = 0;
        decoder.decode_slice(data, &mut pos, true, sink);
        pos
    });
}

/// Positioned reads of the file into one buffer per call, decoded where they lie.
struct Reader<'a> {
    file: &'a File,
    len: u64,
    read_bytes: usize,
    done: &'a AtomicU64,
    progress: &'a (dyn Fn(u64) + Sync),
}

impl Reader<'_> {
    /// Decodes bytes `from..to` into `sink`; returns where the reading stopped (`to`, or the
    /// end of a file that is shorter now).
    fn decode<S: ScanSink>(
        &self,
        buf: &mut Vec<u8>,
        decoder: &mut ScanDecoder,
        feeder: &mut SliceFeeder,
        sink: &mut S,
        from: u64,
        to: u64,
    ) -> io::Result<u64> {
        self.decode_counted(buf, decoder, feeder, sink, from, to, true)
    }

    /// [`Reader::decode`] with no output and no progress (a prefix or a warm-up).
    fn read_quietly(
        &self,
        buf: &mut Vec<u8>,
        decoder: &mut ScanDecoder,
        feeder: &mut SliceFeeder,
        from: u64,
        to: u64,
    ) -> io::Result<u64> {
        self.decode_counted(buf, decoder, feeder, &mut Quiet, from, to, false)
    }

    #[allow(clippy::too_many_arguments)]
    fn decode_counted<S: ScanSink>(
        &self,
        buf: &mut Vec<u8>,
        decoder: &mut ScanDecoder,
        feeder: &mut SliceFeeder,
        sink: &mut S,
        from: u64,
        to: u64,
        counted: bool,
    ) -> io::Result<u64> {
        self.each_piece(buf, from, to, counted, |piece| {
            feeder.feed(piece, |data| {
                let mut pos = 0;
                decoder.decode_slice(data, &mut pos, false, sink);
                pos
            });
        })
    }

    /// Reads `from..to` into `buf` a piece at a time (one buffer per thread, reused: a fresh
    /// one per read would fault its pages in), handing each piece to `f`.
    fn each_piece(
        &self,
        buf: &mut Vec<u8>,
        from: u64,
        to: u64,
        counted: bool,
        mut f: impl FnMut(&[u8]),
    ) -> io::Result<u64> {
        buf.resize(self.read_bytes, 0);
        let mut pos = from;
        while pos < to {
            let want = (to - pos).min(self.read_bytes as u64) as usize;
            let got = read_at_most(self.file, &mut buf[..want], pos)?;
            if got == 0 {
                break;
            }
            f(&buf[..got]);
            pos += got as u64;
            if counted {
                let total = self.done.fetch_add(got as u64, Ordering::Relaxed) + got as u64;
                (self.progress)(total);
            }
        }
        Ok(pos)
    }
}

/// Fills `buf` from `offset` as far as the file goes; the bytes read.
fn read_at_most(file: &File, buf: &mut [u8], offset: u64) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read_at(&mut buf[got..], offset + got as u64) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// The sink of a prefix or warm-up: nothing is kept.
struct Quiet;

impl ScanSink for Quiet {
    fn echo(&mut self, _echo: &TaggedEcho<'_>) {}
}

/// Gives up range `k`'s cut when its thread ends without having set it.
struct GiveUpOnExit<'a> {
    cuts: &'a Cuts,
    k: usize,
}

impl Drop for GiveUpOnExit<'_> {
    fn drop(&mut self) {
        self.cuts.set(self.k, Cut::GivenUp);
    }
}

/// Where a range begins, as its thread finds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cut {
    Pending,
    GivenUp,
    At(u64),
}

/// The ranges' cuts, shared between their threads.
struct Cuts {
    slots: Mutex<Vec<Cut>>,
    changed: Condvar,
}

impl Cuts {
    fn new(n: usize) -> Self {
        let mut slots = vec![Cut::Pending; n];
        slots[0] = Cut::At(0);
        Self {
            slots: Mutex::new(slots),
            changed: Condvar::new(),
        }
    }

    fn set(&self, k: usize, cut: Cut) {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        if slots[k] == Cut::Pending {
            slots[k] = cut;
        }
        self.changed.notify_all();
    }

    /// Where range `k` ends: the cut of the first later range that has one, else `len`;
    /// `None` while a range before that one has not decided.
    fn end_known(&self, k: usize, len: u64) -> Option<u64> {
        let slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        Self::end_in(&slots, k, len)
    }

    fn end_in(slots: &[Cut], k: usize, len: u64) -> Option<u64> {
        for cut in &slots[k + 1..] {
            match cut {
                Cut::Pending => return None,
                Cut::GivenUp => {}
                Cut::At(at) => return Some(*at),
            }
        }
        Some(len)
    }

    /// [`Cuts::end_known`], waiting for it.
    fn wait_end(&self, k: usize, len: u64) -> u64 {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if let Some(end) = Self::end_in(&slots, k, len) {
                return end;
            }
            slots = self.changed.wait(slots).unwrap_or_else(|p| p.into_inner());
        }
    }
}
