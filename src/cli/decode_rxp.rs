//! `onesite decode rxp FILE`: an RXP stream or file as JSON lines on stdout: time-tagged echoes
//! (`--points`, the default) or framed packets (`--packets`); or a summary of packet types
//! (`--summary`). A short report goes to stderr, including where damage was met (byte offsets).
//!
//! `--require-pps` emits only echoes with a locked GPS time (RiVLib's "sync to PPS"). Without
//! `--week` GPS time is given as seconds of week only (`gps_sow_s`); with it also as integer
//! nanoseconds since the GPS epoch (`gps_ns`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, ErrorKind, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use onesite_rxp::packet::PpsUtc;
use onesite_rxp::{Packet, PacketId, RxpError};

use crate::scan::feed::{read_ahead, SliceFeeder};
use crate::scan::ranges::{decode_ranges, RangePlan, RangeReport, RangeSink};
use crate::scan::{
    echo_type_name, lock_name, EchoRecord, ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho,
};
use crate::timetag::{gps_week_of_utc, unix_day_from_civil, ClockConfig, LockState, TimeLabel};

/// Arguments of `onesite decode rxp`.
#[derive(Debug, clap::Args)]
pub struct DecodeRxpArgs {
    /// The RXP file (or raw capture of the RXP stream) to decode.
    pub file: PathBuf,
    /// JSON lines of echoes (the default).
    #[arg(long, conflicts_with_all = ["packets", "summary"])]
    pub points: bool,
    /// JSON lines of framed packets instead of echoes.
    #[arg(long, conflicts_with = "summary")]
    pub packets: bool,
    /// Only a summary: packet counts by type (unknown ones by main/sub), echoes, PPS.
    #[arg(long)]
    pub summary: bool,
    /// Emit only echoes with a locked GPS time (synchronised to PPS).
    #[arg(long)]
    pub require_pps: bool,
    /// GPS week of the PPS labels (GPS time of week, the internal receiver), for absolute GPS
    /// time (`gps_ns`).
    #[arg(long, conflicts_with = "utc_date")]
    pub week: Option<u32>,
    /// The PPS labels are UTC time of day (external receiver sending GGA) of this UTC date
    /// (YYYY-MM-DD); GPS time adds the leap seconds of that date.
    #[arg(long, value_parser = parse_date)]
    pub utc_date: Option<(i32, u32, u32)>,
    /// Threads that decode the file at once for `--summary`, each its own byte range, with
    /// the result of one decoder (0: one per CPU; 1: one decoder; a pipe is always read by
    /// one).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub threads: usize,
    /// How long after the last PPS time is extrapolated (flagged holdover), s.
    #[arg(long, default_value_t = ClockConfig::default().holdover_s)]
    pub holdover_s: f64,
}

/// Damage reports printed individually on stderr before only counting them.
const MAX_REPORTED: u64 = 20;
/// Read size, bytes: each read is decoded where it lies (no copy) while the next is read on a
/// second thread; large reads keep the system calls few.
const READ_BUFFER: usize = 4 << 20;

/// What is written to stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Points,
    Packets,
    Summary,
}

/// Runs `onesite decode rxp`.
pub fn run(args: DecodeRxpArgs) -> anyhow::Result<ExitCode> {
    let name = args.file.display().to_string();
    crate::sniff::expect_file(
        &args.file,
        &[crate::sniff::FileKind::RxpStream],
        "an RXP stream",
    )?;
    let mut file = File::open(&args.file).with_context(|| format!("cannot open {name}"))?;
    let mode = if args.summary {
        Mode::Summary
    } else if args.packets {
        Mode::Packets
    } else {
        Mode::Points
    };
    anyhow::ensure!(
        args.holdover_s.is_finite() && args.holdover_s >= 0.0,
        "--holdover-s must be a non-negative number of seconds"
    );
    let clock = ClockConfig {
        holdover_s: args.holdover_s,
        ..ClockConfig::default()
    };
    let config = ScanConfig {
        clock,
        label: match args.utc_date {
            Some((y, m, d)) => TimeLabel::UtcDay {
                unix_day: unix_day_from_civil(y, m, d),
                leap_s: None,
            },
            None => TimeLabel::GpsWeek {
                week: args.week.unwrap_or(0),
            },
        },
        emit_packets: mode == Mode::Packets,
    };
    let stdout = std::io::stdout();
    let mut out = BufWriter::with_capacity(1 << 16, stdout.lock());
    let mut run = Run {
        mode,
        require_pps: args.require_pps,
        week_given: args.week.is_some() || args.utc_date.is_some(),
        tally: Tally::default(),
        line: String::with_capacity(512),
        live: true,
    };
    // The summary of a regular file is decoded in byte ranges on every CPU.
    let plan = RangePlan::with_threads(args.threads);
    let len = file
        .metadata()
        .map_or(None, |m| m.is_file().then_some(m.len()));
    if let (Mode::Summary, Some(len), true) = (mode, len, plan.ranges > 1) {
        let bar = super::progress::FileProgress::new(&args.file, len, true);
        let summary = summary_of_file(&file, len, &name, config, &run, &plan, |n| bar.set(n))
            .with_context(|| format!("cannot read {name}"))?;
        bar.finish();
        let written = out
            .write_all(summary.text.as_bytes())
            .and_then(|()| out.flush());
        return finish(
            &summary.report,
            summary.packets,
            &name,
            summary.ranges.bytes,
            written,
        );
    }
    let mut decoder = ScanDecoder::new(config);
    let mut feeder = SliceFeeder::new();
    let mut failed = None;
    let mut decode = |run: &mut Run, data: &[u8], eof: bool| -> usize {
        let mut pos = 0;
        let mut sink = Sink {
            run,
            out: &mut out,
            failed: None,
        };
        decoder.decode_slice(data, &mut pos, eof, &mut sink);
        if let Some(e) = sink.failed {
            failed.get_or_insert(e);
        }
        pos
    };
    // The bar shares the terminal only with the summary, not with the lines on stdout.
    let bar = super::progress::FileProgress::of_file(
        &args.file,
        mode == Mode::Summary || super::progress::stdout_redirected(),
    );
    let read = read_ahead(&mut file, READ_BUFFER, |piece| {
        bar.add(piece.len() as u64);
        feeder.feed(piece, |data| decode(&mut run, data, false));
    });
    feeder.finish(|data| decode(&mut run, data, true));
    bar.finish();
    let written = (|| -> std::io::Result<()> {
        if let Some(e) = failed {
            return Err(e);
        }
        if mode == Mode::Summary {
            run.write_summary(&decoder, &mut out)?;
        }
        out.flush()
    })();
    let read_total = read.with_context(|| format!("cannot read {name}"))?;
    let packets = decoder.framer().stats().packets;
    let report = run.report(&decoder, &name, read_total);
    finish(&report, packets, &name, read_total, written)
}

/// The `--summary` of a regular file decoded in byte ranges ([`summary_of_file`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileSummary {
    /// What goes to stdout.
    pub text: String,
    /// The report line for stderr.
    pub report: String,
    /// Every damage report, in stream order (the first [`MAX_REPORTED`] were printed on
    /// stderr as they were met).
    pub damage: Vec<String>,
    /// Packets framed.
    pub packets: u64,
    /// What the ranges did.
    pub ranges: RangeReport,
}

/// `onesite decode rxp --summary` of `file`, a regular file of `len` bytes named `name`,
/// decoded in the byte ranges of `plan` ([`crate::scan::ranges`]); `settings` gives the
/// counting rules (`--require-pps`, week). `progress` gets the bytes decoded so far.
fn summary_of_file(
    file: &File,
    len: u64,
    name: &str,
    config: ScanConfig,
    settings: &Run,
    plan: &RangePlan,
    progress: impl Fn(u64) + Sync,
) -> std::io::Result<FileSummary> {
    let make = || SummaryRange {
        run: settings.clone_settings(),
        garbage_base: 0,
        inconsistent_base: 0,
    };
    let (decoder, range, ranges) = decode_ranges(file, len, config, plan, make, progress)?;
    let mut text = Vec::new();
    range.run.write_summary(&decoder, &mut text)?;
    Ok(FileSummary {
        text: String::from_utf8_lossy(&text).into_owned(),
        report: range.run.report(&decoder, name, ranges.bytes),
        packets: decoder.framer().stats().packets,
        damage: range.run.tally.damage,
        ranges,
    })
}

/// The `--summary` of `path` with one thread per range of `plan`, the labels meaning `label`:
/// [`summary_of_file`] for tests and benchmarks.
pub fn summary_of_path(
    path: &std::path::Path,
    label: TimeLabel,
    plan: &RangePlan,
) -> anyhow::Result<FileSummary> {
    let file = File::open(path)?;
    let len = file.metadata()?.len();
    let settings = Run {
        mode: Mode::Summary,
        require_pps: false,
        week_given: false,
        tally: Tally::default(),
        line: String::new(),
        live: false,
    };
    let config = ScanConfig {
        label,
        ..ScanConfig::default()
    };
    let name = path.display().to_string();
    Ok(summary_of_file(
        &file,
        len,
        &name,
        config,
        &settings,
        plan,
        |_| {},
    )?)
}

/// The end of a decoding: stdout's fate, the report on stderr, a file of no packet refused.
fn finish(
    report: &str,
    packets: u64,
    name: &str,
    read_total: u64,
    written: std::io::Result<()>,
) -> anyhow::Result<ExitCode> {
    match written {
        Ok(()) => {}
        Err(e) if e.kind() == ErrorKind::BrokenPipe => return Ok(ExitCode::SUCCESS),
        Err(e) => return Err(e).with_context(|| format!("while decoding {name}")),
    }
    eprintln!("{report}");
    anyhow::ensure!(
        packets > 0,
        "{name} holds no RXP packet ({read_total} bytes read)"
    );
    Ok(ExitCode::SUCCESS)
}

#[derive(Debug, Default)]
struct Tally {
    echoes: u64,
    emitted: u64,
    by_lock: [u64; 3],
    pps_records: u64,
    last_utc: Option<PpsUtc>,
    errors: u64,
    garbage_seen: u64,
    inconsistent_seen: u64,
    damage: Vec<String>,
}

struct Run {
    mode: Mode,
    require_pps: bool,
    week_given: bool,
    tally: Tally,
    line: String,
    /// Whether damage reports are printed as they are met (not in a later byte range, whose
    /// reports are printed when it is appended).
    live: bool,
}

/// The decoder's output into a [`Run`] and stdout; the first write error stops the writing.
struct Sink<'a, W: Write> {
    run: &'a mut Run,
    out: &'a mut W,
    failed: Option<std::io::Error>,
}

impl<W: Write> ScanSink for Sink<'_, W> {
    #[inline]
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        if self.failed.is_none() {
            if let Err(e) = self.run.echo(echo, self.out) {
                self.failed = Some(e);
            }
        }
    }

    fn event(&mut self, event: ScanEvent) {
        if self.failed.is_none() {
            if let Err(e) = self.run.event(event, self.out) {
                self.failed = Some(e);
            }
        }
    }

    fn error(&mut self, error: RxpError, decoder: &ScanDecoder) {
        self.run.rejected(error, decoder);
    }

    fn after_packet(&mut self, decoder: &ScanDecoder) {
        self.run.note_garbage(decoder);
        self.run.note_inconsistency(decoder);
    }
}

/// The summary of one byte range of a file ([`crate::scan::ranges`]): nothing is written
/// while decoding; a later range's damage reports are printed when it is appended.
struct SummaryRange {
    run: Run,
    /// The decoder's garbage and inconsistency counts where a later range began.
    garbage_base: u64,
    inconsistent_base: u64,
}

impl ScanSink for SummaryRange {
    #[inline]
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        // The summary writes nothing per echo (no error to keep).
        let _ = self.run.echo(echo, &mut std::io::sink());
    }

    fn event(&mut self, event: ScanEvent) {
        let _ = self.run.event(event, &mut std::io::sink());
    }

    fn error(&mut self, error: RxpError, decoder: &ScanDecoder) {
        self.run.rejected(error, decoder);
    }

    fn after_packet(&mut self, decoder: &ScanDecoder) {
        self.run.note_garbage(decoder);
        self.run.note_inconsistency(decoder);
    }
}

impl RangeSink for SummaryRange {
    fn begin(&mut self, decoder: &ScanDecoder) {
        self.run.live = false;
        self.garbage_base = decoder.garbage_reported();
        self.inconsistent_base = decoder.assembler().stats().inconsistencies();
        self.run.tally.garbage_seen = self.garbage_base;
        self.run.tally.inconsistent_seen = self.inconsistent_base;
    }

    fn append(&mut self, later: Self) {
        // Destructured whole, so that a new count cannot be left out of the join.
        let Tally {
            echoes,
            emitted,
            by_lock,
            pps_records,
            last_utc,
            errors,
            garbage_seen,
            inconsistent_seen,
            damage,
        } = later.run.tally;
        let t = &mut self.run.tally;
        t.echoes += echoes;
        t.emitted += emitted;
        for (a, b) in t.by_lock.iter_mut().zip(by_lock) {
            *a += b;
        }
        t.pps_records += pps_records;
        t.last_utc = last_utc.or(t.last_utc);
        t.errors += errors;
        t.garbage_seen += garbage_seen - later.garbage_base;
        t.inconsistent_seen += inconsistent_seen - later.inconsistent_base;
        for text in damage {
            self.run.damage(text);
        }
    }
}

impl Run {
    /// A run of the same settings with nothing counted yet.
    fn clone_settings(&self) -> Run {
        Run {
            mode: self.mode,
            require_pps: self.require_pps,
            week_given: self.week_given,
            tally: Tally::default(),
            line: String::new(),
            live: self.live,
        }
    }

    fn rejected(&mut self, error: RxpError, decoder: &ScanDecoder) {
        self.tally.errors += 1;
        self.damage(format!(
            "damaged at byte offset {}: {error}",
            decoder.framer().stream_offset()
        ));
    }

    fn note_garbage(&mut self, decoder: &ScanDecoder) {
        let garbage = decoder.framer().stats().garbage_bytes;
        if garbage > self.tally.garbage_seen {
            let n = garbage - self.tally.garbage_seen;
            self.tally.garbage_seen = garbage;
            self.damage(format!(
                "skipped {n} bytes that are not RXP packets, resynchronised before byte offset {}",
                decoder.framer().stream_offset()
            ));
        }
    }

    /// Damage inside packet payloads is invisible to the framer (a packet runs to the next
    /// marker); it shows as shots and echoes that do not add up.
    fn note_inconsistency(&mut self, decoder: &ScanDecoder) {
        let a = decoder.assembler().stats();
        let bad =
            a.echoes_without_shot + a.missing_echoes + a.orphan_shot_frames + a.orphan_echo_frames;
        if bad > self.tally.inconsistent_seen {
            let n = bad - self.tally.inconsistent_seen;
            self.tally.inconsistent_seen = bad;
            self.damage(format!(
                "{n} shots/echoes do not add up (damaged payload?) before byte offset {}",
                decoder.framer().stream_offset()
            ));
        }
    }

    fn damage(&mut self, text: String) {
        if self.live && (self.tally.damage.len() as u64) < MAX_REPORTED {
            eprintln!("onesite: rxp: {text}");
        }
        self.tally.damage.push(text);
    }

    /// One echo: counted by lock state; in points mode written with its SOCS position (the
    /// summary never computes positions).
    #[inline]
    fn echo(&mut self, e: &TaggedEcho<'_>, out: &mut impl Write) -> std::io::Result<()> {
        self.tally.echoes += 1;
        self.tally.by_lock[lock_index(e.tag.lock)] += 1;
        if self.require_pps && e.tag.lock != LockState::Locked {
            return Ok(());
        }
        self.tally.emitted += 1;
        if self.mode == Mode::Points {
            self.line.clear();
            echo_json(&mut self.line, &e.record(), self.week_given);
            out.write_all(self.line.as_bytes())?;
        }
        Ok(())
    }

    fn event(&mut self, event: ScanEvent, out: &mut impl Write) -> std::io::Result<()> {
        match event {
            ScanEvent::Pps { pps, .. } => {
                self.tally.pps_records += 1;
                if pps.utc.is_some() {
                    self.tally.last_utc = pps.utc;
                }
            }
            ScanEvent::Packet {
                offset,
                id,
                payload_len,
                packet,
            } if self.mode == Mode::Packets => {
                self.line.clear();
                packet_json(&mut self.line, offset, id, payload_len, &packet);
                out.write_all(self.line.as_bytes())?;
            }
            _ => {}
        }
        Ok(())
    }

    fn write_summary(&self, decoder: &ScanDecoder, out: &mut impl Write) -> std::io::Result<()> {
        let counts = decoder.packet_counts();
        let (known, unknown): (BTreeMap<PacketId, u64>, BTreeMap<PacketId, u64>) =
            counts.iter().partition(|(id, _)| id.name().is_some());
        writeln!(out, "packets by type (main/sub name count):")?;
        for (id, n) in &known {
            writeln!(
                out,
                "  {}/{} {} {n}",
                id.main,
                id.sub,
                id.name().unwrap_or("?")
            )?;
        }
        writeln!(out, "unknown packet types (main/sub count):")?;
        for (id, n) in &unknown {
            writeln!(out, "  {}/{} {n}", id.main, id.sub)?;
        }
        if decoder.other_packets() > 0 {
            writeln!(out, "  (more ids) {}", decoder.other_packets())?;
        }
        let total: u64 = counts.values().sum::<u64>() + decoder.other_packets();
        writeln!(out, "packets {total}")?;
        let asm = decoder.assembler().stats();
        let t = &self.tally;
        writeln!(
            out,
            "shots {} echoes {} locked {} holdover {} unlocked {} emitted {}",
            asm.shots, t.echoes, t.by_lock[0], t.by_lock[1], t.by_lock[2], t.emitted
        )?;
        let clock = decoder.tagger().clock();
        let c = clock.stats();
        let drift = clock
            .drift_ppm()
            .map_or("none".to_string(), |d| format!("{d:.3} ppm"));
        writeln!(
            out,
            "pps records {} pulses accepted {} duplicates {} rejected {} reanchored {} drift {drift}",
            t.pps_records, c.accepted, c.duplicates, c.rejected, c.reanchored
        )?;
        if c.bad_time_units > 0 {
            writeln!(
                out,
                "units packets with a time unit no scanner has (ignored): {}",
                c.bad_time_units
            )?;
        }
        if c.out_of_range > 0 || decoder.gps_out_of_range() > 0 {
            writeln!(
                out,
                "out of range: pps labels {} echo gps times {}",
                c.out_of_range,
                decoder.gps_out_of_range()
            )?;
        }
        if let Some(u) = t.last_utc {
            // GPS - UTC is not in pps_sync_ext; the table value is used (the UTC fields are
            // only trustworthy with the "leap seconds known" flag, reference §4.1).
            let sod = u32::from(u.hour) * 3600 + u32::from(u.minute) * 60 + u32::from(u.second);
            let week = gps_week_of_utc(
                i32::from(u.year),
                u32::from(u.month),
                u32::from(u.day),
                sod,
                None,
            );
            writeln!(
                out,
                "pps utc {:04}-{:02}-{:02}T{:02}:{:02}:{:02} flags {:#04x} gps week {}{}",
                u.year,
                u.month,
                u.day,
                u.hour,
                u.minute,
                u.second,
                u.flags,
                week.map_or("unknown".to_string(), |w| w.to_string()),
                if u.flags & PpsUtc::LEAP_SECONDS_KNOWN == 0 {
                    " (leap seconds not known to the receiver)"
                } else {
                    ""
                }
            )?;
        }
        Ok(())
    }

    fn report(&self, decoder: &ScanDecoder, name: &str, read_total: u64) -> String {
        let fs = decoder.framer().stats();
        let t = &self.tally;
        let mut s = format!(
            "onesite: rxp: {name}: {read_total} bytes, {} packets, {} echoes ({} emitted), {} errors",
            fs.packets, t.echoes, t.emitted, t.errors
        );
        if t.damage.len() as u64 > MAX_REPORTED {
            s.push_str(&format!(
                ", {} damage reports not shown",
                t.damage.len() as u64 - MAX_REPORTED
            ));
        }
        if fs.garbage_bytes > 0 {
            s.push_str(&format!(", {} bytes skipped", fs.garbage_bytes));
        }
        if fs.truncated_tail_bytes > 0 || fs.bad_escape_bytes > 0 && t.errors > 0 {
            let stop = read_total.saturating_sub(fs.truncated_tail_bytes);
            s.push_str(&format!(
                "; stream truncated: decoded up to byte offset {stop} ({} bytes of an unfinished packet dropped)",
                fs.truncated_tail_bytes
            ));
        }
        if decoder.tagger().clock().stats().rejected > 0 {
            s.push_str(&format!(
                ", {} PPS pulses rejected",
                decoder.tagger().clock().stats().rejected
            ));
        }
        s
    }
}

fn packet_json(out: &mut String, offset: u64, id: PacketId, payload_len: usize, packet: &Packet) {
    use std::fmt::Write as _;
    let name = id.name().unwrap_or("unknown");
    // Unknown payloads as hex (first 64 bytes), known packets as their fields.
    let detail = match packet {
        Packet::Unknown { payload, .. } => {
            let hex: String = payload
                .iter()
                .take(64)
                .map(|b| format!("{b:02x}"))
                .collect();
            format!("null,\"payload_hex\":\"{hex}\"")
        }
        known => packet_fields(known),
    };
    let _ = writeln!(
        out,
        "{{\"offset\":{offset},\"main\":{},\"sub\":{},\"name\":\"{name}\",\"payload_bytes\":{payload_len},\"packet\":{detail}}}",
        id.main, id.sub
    );
}

/// A known packet's fields as a JSON object (`null` for packets without fields, e.g.
/// `meas_start`); the packet type is in `name`.
fn packet_fields(packet: &Packet) -> String {
    let value = match serde_json::to_value(packet) {
        // Externally tagged: `{"Header": {...}}`, `{"LineStart": "Up"}`, or `"MeasStart"`.
        Ok(serde_json::Value::Object(mut map)) if map.len() == 1 => map
            .values_mut()
            .next()
            .map(serde_json::Value::take)
            .unwrap_or_default(),
        _ => serde_json::Value::Null,
    };
    let value = match value {
        serde_json::Value::Object(_) => value,
        serde_json::Value::Null => value,
        other => serde_json::json!({ "value": other }),
    };
    value.to_string()
}

fn lock_index(l: LockState) -> usize {
    match l {
        LockState::Locked => 0,
        LockState::Holdover => 1,
        LockState::Unlocked => 2,
    }
}

fn parse_date(text: &str) -> Result<(i32, u32, u32), String> {
    let parts: Vec<&str> = text.split('-').collect();
    let bad = || format!("`{text}` is not a date YYYY-MM-DD");
    let [y, m, d] = parts.as_slice() else {
        return Err(bad());
    };
    let (y, m, d) = (
        y.parse::<i32>().map_err(|_| bad())?,
        m.parse::<u32>().map_err(|_| bad())?,
        d.parse::<u32>().map_err(|_| bad())?,
    );
    if !(1980..=2200).contains(&y) || !(1..=12).contains(&m) || !(1..=31).contains(&d) {
        return Err(bad());
    }
    Ok((y, m, d))
}

/// A number for JSON: shortest exact decimal, `null` when not finite.
fn num(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    if x.is_finite() {
        let _ = write!(out, "{x}");
    } else {
        out.push_str("null");
    }
}

fn echo_json(out: &mut String, e: &EchoRecord, week_given: bool) {
    use std::fmt::Write as _;
    let _ = write!(out, "{{\"shot\":{},\"internal_s\":", e.shot_index);
    num(out, e.internal_s);
    out.push_str(",\"gps_sow_s\":");
    match e.gps {
        Some(g) => num(out, g.sow_s()),
        None => out.push_str("null"),
    }
    if week_given {
        out.push_str(",\"gps_ns\":");
        match e.gps {
            Some(g) => {
                let _ = write!(out, "{}", g.ns());
            }
            None => out.push_str("null"),
        }
    }
    let _ = write!(out, ",\"lock\":\"{}\",\"range_m\":", lock_name(e.lock));
    num(out, e.range_m);
    out.push_str(",\"amplitude_db\":");
    num32(out, e.amplitude_db);
    out.push_str(",\"reflectance_db\":");
    num32(out, e.reflectance_db);
    let _ = write!(
        out,
        ",\"deviation\":{},\"echo_type\":\"{}\",\"return_number\":{},\"num_returns\":{},\"line_angle_rad\":",
        e.deviation,
        echo_type_name(e.echo_type),
        e.return_number,
        e.num_returns
    );
    num(out, e.line_angle_rad);
    out.push_str(",\"frame_angle_rad\":");
    num(out, e.frame_angle_rad);
    out.push_str(",\"x_m\":");
    num(out, e.xyz_socs_m[0]);
    out.push_str(",\"y_m\":");
    num(out, e.xyz_socs_m[1]);
    out.push_str(",\"z_m\":");
    num(out, e.xyz_socs_m[2]);
    out.push_str("}\n");
}

/// An f32 for JSON at its own precision (`19.87`, not `19.8700008392334`).
fn num32(out: &mut String, x: f32) {
    use std::fmt::Write as _;
    if x.is_finite() {
        let _ = write!(out, "{x}");
    } else {
        out.push_str("null");
    }
}
