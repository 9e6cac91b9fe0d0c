//! Structure-aware RXP streams: an [`arbitrary`] description of a scan (clock, drift, shots,
//! PPS edges, losses, odd packets, garbage) written with the crate's own [`RxpWriter`], so that
//! most inputs carry a consistent PPS train and reach a PPS-locked time-tagger, while every
//! field can still take hostile values (raw PPS values, week numbers, units).

use arbitrary::Arbitrary;
use bytes::BytesMut;
use onesite_rxp::packet::{Header, PpsSource, PpsSync, PpsUtc, RawEcho, ShotValues, Units};
use onesite_rxp::{PacketId, RxpWriter};

/// Nominal 32-bit counter tick, s (the simulator's VZ-400 value).
pub const TIME_UNIT_S: f64 = 1.25e-7;
/// Fine ticks per coarse tick.
const FINE: f64 = 65_536.0;

/// What the PPS labels mean for the decoder.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub enum LabelChoice {
    /// A plausible week (2000 + n).
    Week(u8),
    /// Any week from the wire (POS Group 3 is a u32).
    AnyWeek(u32),
    /// UTC day labels: any day, any reported leap count.
    UtcDay(i64, Option<i32>),
}

impl LabelChoice {
    /// The decoder's label meaning.
    pub fn label(self) -> onesite::timetag::TimeLabel {
        use onesite::timetag::TimeLabel;
        match self {
            LabelChoice::Week(n) => TimeLabel::GpsWeek {
                week: 2000 + u32::from(n),
            },
            LabelChoice::AnyWeek(week) => TimeLabel::GpsWeek { week },
            LabelChoice::UtcDay(unix_day, leap_s) => TimeLabel::UtcDay { unix_day, leap_s },
        }
    }
}

/// One step of the scan.
#[derive(Debug, Clone, Arbitrary)]
pub enum Op {
    /// `n` shots `dt_us` apart (PPS edges crossed on the way are written in order).
    Shots {
        /// High-resolution forms.
        hr: bool,
        /// Packed (key + frame) or plain forms.
        packed: bool,
        /// Number of shots.
        n: u8,
        /// Echoes per shot (0..=7 used).
        echoes: u8,
        /// Time between shots, µs.
        dt_us: u16,
        /// Seed of the echo and angle values.
        seed: u32,
    },
    /// Time passes without shots, ms.
    Wait(u16),
    /// PPS output on or off (PPS loss).
    Pps(bool),
    /// One PPS packet with any values.
    RawPps {
        /// Form (low two bits: ext, hr).
        form: u8,
        /// Counter.
        systime: u64,
        /// Label.
        pps: u64,
        /// UTC fields.
        utc: (u16, u8, u8, u8, u8, u8, u8),
    },
    /// A false pulse: a consistent label with a counter offset.
    FalsePps(i32),
    /// A new `header` (new counter epoch for the decoder).
    Header,
    /// A `units` packet with this tick length (nominal when `None`).
    Units(Option<f32>),
    /// A payload-less packet.
    Marker(u8),
    /// Any packet from raw words.
    Raw {
        /// Id main.
        main: u16,
        /// Id sub.
        sub: u16,
        /// Payload words.
        words: Vec<u32>,
    },
    /// Bytes between packets.
    Garbage(Vec<u8>),
    /// The decoder learns a new week (as when POS Group 3 arrives).
    SetWeek(u32),
}

/// A whole generated input.
#[derive(Debug, Clone, Arbitrary)]
pub struct ScanInput {
    /// Label meaning at the start.
    pub label: LabelChoice,
    /// Clock drift of the counter, ppm (within the model's 200 ppm tolerance).
    pub drift_ppm: i8,
    /// Counter at the start (32-bit ticks).
    pub start_counter: u32,
    /// Seconds of week of the first edge (any u32; a plausible one modulo a week).
    pub start_sow: u32,
    /// Chunk lengths for the byte stream (cyclic; empty: one chunk).
    pub chunk_lens: Vec<u16>,
    /// The scan.
    pub ops: Vec<Op>,
}

/// Something the decoder is told between bytes.
#[derive(Debug, Clone, Copy)]
pub enum Control {
    /// Feed bytes up to this stream offset, then set this week.
    SetWeek(usize, u32),
}

/// The bytes of a [`ScanInput`] and the controls to apply on the way.
pub struct Generated {
    /// The RXP stream.
    pub bytes: BytesMut,
    /// Week changes at byte offsets.
    pub controls: Vec<Control>,
}

const MARKERS: [PacketId; 12] = [
    PacketId::MEAS_START,
    PacketId::MEAS_STOP,
    PacketId::LINE_START,
    PacketId::LINE_STOP,
    PacketId::LINE_START_UP,
    PacketId::LINE_START_DN,
    PacketId::FRAME_START,
    PacketId::FRAME_STOP,
    PacketId::FRAME_START_UP,
    PacketId::FRAME_START_DN,
    PacketId::VOID_DATA,
    PacketId::HEADER,
];

struct Clock {
    /// Seconds since the start.
    t_s: f64,
    start_counter: u32,
    rate: f64,
    start_sow: u32,
    next_edge: u64,
    pps_on: bool,
}

impl Clock {
    fn fine_at(&self, t_s: f64) -> u64 {
        let fine = t_s * self.rate / TIME_UNIT_S * FINE;
        (u64::from(self.start_counter) << 16).wrapping_add(fine as u64)
    }
}

/// xorshift64*: cheap values for echoes and angles.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

/// At most this many shots in one input (bounds a single execution).
const MAX_SHOTS: usize = 20_000;

/// Writes the stream of `input`.
pub fn generate(input: &ScanInput) -> Generated {
    let mut w = RxpWriter::with_capacity(1 << 16);
    w.preamble();
    w.header(&Header {
        type_id: "VZ-400".into(),
        build: "fuzz".into(),
        serial: "S0".into(),
        id_table: vec![
            PacketId::LASER_SHOT_2ANGLES_HR,
            PacketId::ECHO,
            PacketId::PACKED_KEY_SHOT_HR,
            PacketId::PACKED_FRAME_SHOT_HR,
            PacketId::PACKED_KEY_ECHO_HR,
            PacketId::PACKED_FRAME_ECHO_HR,
            PacketId::PPS_SYNC_EXT,
            PacketId::PPS_SYNC,
        ],
    });
    write_units(&mut w, None);
    let mut clock = Clock {
        t_s: 0.0,
        start_counter: input.start_counter,
        rate: 1.0 + f64::from(input.drift_ppm) * 1e-6,
        start_sow: input.start_sow,
        next_edge: 0,
        pps_on: true,
    };
    // Two edges before the first shot (t = 0 s and 1 s): shots in the next 1.5 s are locked.
    clock.t_s = 1.0;
    write_edges(&mut w, &mut clock);
    let mut controls = Vec::new();
    let mut out = BytesMut::new();
    let mut shots_left = MAX_SHOTS;
    let mut shots: Vec<ShotValues> = Vec::new();
    let mut echoes: Vec<RawEcho> = Vec::new();
    for op in &input.ops {
        match op {
            Op::Shots {
                hr,
                packed,
                n,
                echoes: ne,
                dt_us,
                seed,
            } => {
                let mut rng = Rng(u64::from(*seed) | 1);
                let dt_s = f64::from(*dt_us) * 1e-6;
                let n = usize::from(*n).min(shots_left);
                shots_left -= n;
                for _ in 0..n {
                    clock.t_s += dt_s;
                    if edges_due(&clock) {
                        flush(&mut w, *hr, *packed, &mut shots, &mut echoes);
                        write_edges(&mut w, &mut clock);
                    }
                    let fine = clock.fine_at(clock.t_s);
                    let k = (*ne % 8) as u8;
                    shots.push(ShotValues {
                        systime: if *hr { fine } else { fine >> 16 },
                        num_echoes: k,
                        line_angle: (rng.next() % (1 << 24)) as i64,
                        frame_angle: (rng.next() % (1 << 32)) as i64,
                    });
                    for _ in 0..k {
                        let r = rng.next();
                        echoes.push(RawEcho {
                            range: (r % 2_000_000) as i32,
                            ampl: (r >> 24) as u16,
                            refl: (r >> 40) as i16,
                            flags: (r >> 56) as u16 & 0xF,
                            dev: (r >> 8) as i16,
                        });
                    }
                }
                flush(&mut w, *hr, *packed, &mut shots, &mut echoes);
            }
            Op::Wait(ms) => {
                clock.t_s += f64::from(*ms) * 1e-3;
                write_edges(&mut w, &mut clock);
            }
            Op::Pps(on) => clock.pps_on = *on,
            Op::RawPps {
                form,
                systime,
                pps,
                utc,
            } => {
                let source = match form & 3 {
                    0 => PpsSource::PpsSync,
                    1 => PpsSource::PpsSyncExt,
                    2 => PpsSource::PpsSyncHr,
                    _ => PpsSource::PpsSyncHrExt,
                };
                w.write(&PpsSync {
                    source,
                    systime: *systime,
                    pps: *pps,
                    utc: source.is_ext().then_some(PpsUtc {
                        year: utc.0,
                        month: utc.1,
                        day: utc.2,
                        hour: utc.3,
                        minute: utc.4,
                        second: utc.5,
                        flags: utc.6,
                    }),
                    stream_offset: 0,
                });
            }
            Op::FalsePps(offset) => {
                let edge = clock.next_edge;
                let fine = clock.fine_at(edge as f64).wrapping_add(*offset as u64);
                w.write(&PpsSync {
                    source: PpsSource::PpsSync,
                    systime: fine >> 16,
                    pps: label_ms(&clock, edge),
                    utc: None,
                    stream_offset: 0,
                });
            }
            Op::Header => {
                w.header(&Header::default());
            }
            Op::Units(unit) => write_units(&mut w, *unit),
            Op::Marker(k) => {
                w.marker(MARKERS[usize::from(*k) % MARKERS.len()]);
            }
            Op::Raw { main, sub, words } => {
                w.raw(PacketId::new(*main, *sub), &words[..words.len().min(4096)]);
            }
            Op::Garbage(bytes) => {
                // Bytes between packets, outside any escaping.
                out.extend_from_slice(&w.take());
                out.extend_from_slice(bytes);
            }
            Op::SetWeek(week) => controls.push(Control::SetWeek(out.len() + w.len(), *week)),
        }
    }
    out.extend_from_slice(&w.take());
    Generated {
        bytes: out,
        controls,
    }
}

/// The label of an edge, ms of week: wraps at the week like a real receiver's (a week
/// rollover when the start is near the end of a week); a start beyond a week (top bit set)
/// is kept as is (hostile labels).
fn label_ms(clock: &Clock, edge: u64) -> u64 {
    let sow = u64::from(clock.start_sow);
    if sow >= 1 << 31 {
        (sow + edge) * 1000
    } else {
        ((sow + edge) % 604_800) * 1000
    }
}

fn edges_due(clock: &Clock) -> bool {
    clock.next_edge as f64 <= clock.t_s
}

/// Writes the PPS pairs (`_ext` then plain, as the scanner does) of every edge up to now.
fn write_edges(w: &mut RxpWriter, clock: &mut Clock) {
    let mut written = 0;
    while clock.next_edge as f64 <= clock.t_s {
        let edge = clock.next_edge;
        clock.next_edge += 1;
        if !clock.pps_on || written > 64 {
            continue;
        }
        written += 1;
        let fine = clock.fine_at(edge as f64);
        let ms = label_ms(clock, edge);
        for source in [PpsSource::PpsSyncExt, PpsSource::PpsSync] {
            w.write(&PpsSync {
                source,
                systime: fine >> 16,
                pps: ms,
                utc: source.is_ext().then_some(PpsUtc {
                    year: 2024,
                    month: 5,
                    day: 1,
                    hour: 12,
                    minute: 0,
                    second: 0,
                    flags: 7,
                }),
                stream_offset: 0,
            });
        }
    }
}

fn flush(
    w: &mut RxpWriter,
    hr: bool,
    packed: bool,
    shots: &mut Vec<ShotValues>,
    echoes: &mut Vec<RawEcho>,
) {
    if shots.is_empty() {
        return;
    }
    if packed {
        w.packed_shots_with_echoes(hr, shots, echoes);
    } else {
        let mut k = 0;
        for s in shots.iter() {
            let n = usize::from(s.num_echoes);
            w.plain_shot(hr, s, &echoes[k..k + n]);
            k += n;
        }
    }
    shots.clear();
    echoes.clear();
}

fn write_units(w: &mut RxpWriter, unit: Option<f32>) {
    let t = unit.unwrap_or(TIME_UNIT_S as f32);
    w.write(&Units {
        level: 2,
        range_unit_m: 0.00025,
        line_circle_count: 1 << 24,
        frame_circle_count: 1 << 30,
        time_unit_s: t,
        amplitude_unit_db: Some(0.01),
        time_unit_hi_prec_s: Some(t / 65_536.0),
        ..Default::default()
    });
}
