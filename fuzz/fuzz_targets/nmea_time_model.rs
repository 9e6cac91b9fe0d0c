//! The NMEA + PPS time model fed with parsed sentences and PPS edges on a host clock.
//! Structure-aware: sentences are built from arbitrary fields (hostile dates and times, valid
//! checksums) or taken as raw lines; the host clock moves by arbitrary steps (backwards too).
#![no_main]
use arbitrary::Arbitrary;
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_nmea::{encode_sentence, parse_time_sentence, NmeaFramer, TimeModel, TimeModelConfig};

#[derive(Debug, Arbitrary)]
enum Event {
    /// A PPS edge `dt` ns after the previous event.
    Edge(u32),
    /// A ZDA with these fields `dt` ns later.
    Zda {
        dt: u32,
        h: u8,
        m: u8,
        s: u8,
        cs: u8,
        day: u8,
        month: u8,
        year: u16,
    },
    /// A GGA with this time and quality.
    Gga {
        dt: u32,
        h: u8,
        m: u8,
        s: u8,
        quality: u8,
    },
    /// An RMC with this time, date and status.
    Rmc {
        dt: u32,
        h: u8,
        m: u8,
        s: u8,
        day: u8,
        month: u8,
        year: u8,
        valid: bool,
    },
    /// A raw line.
    Raw { dt: u32, line: String },
    /// The host clock moves by this (either sign), no event.
    Jump(i32),
    /// Status query.
    Status(u32),
}

#[derive(Debug, Arbitrary)]
struct Input {
    start_s: u32,
    timing_before: bool,
    /// A regular train: `n` seconds of edge + ZDA pairs first (so locks are reached).
    train: u8,
    train_date: (u16, u8, u8),
    events: Vec<Event>,
}

fuzz_target!(|input: Input| {
    let mut cfg = TimeModelConfig::default();
    if input.timing_before {
        cfg.sentence_timing = onesite_nmea::SentenceTiming::BeforeEdge;
    }
    let mut model = TimeModel::new(cfg);
    let mut framer = NmeaFramer::new();
    let mut buf = BytesMut::new();
    let mut host: i64 = i64::from(input.start_s) * 1_000_000_000;
    let mut feed_line = |model: &mut TimeModel, text: &str, host: i64| {
        buf.extend_from_slice(text.as_bytes());
        loop {
            match framer.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(line)) => {
                    if let Ok(Some(s)) = parse_time_sentence(line.as_str()) {
                        model.on_sentence(&s, host);
                    }
                }
                Err(_) => {}
            }
        }
    };
    let (y, mo, d) = input.train_date;
    for k in 0..u64::from(input.train.min(30)) {
        host += 1_000_000_000;
        model.on_pps_edge(host);
        let sod = (k % 86_400) as u32;
        let body = format!(
            "GPZDA,{:02}{:02}{:02}.00,{:02},{:02},{:04},00,00",
            sod / 3600,
            sod / 60 % 60,
            sod % 60,
            d,
            mo,
            y
        );
        feed_line(&mut model, &encode_sentence(&body), host + 50_000_000);
        model.advance(host + 60_000_000);
        while model.pop_fix().is_some() {}
    }
    for e in input.events.iter().take(512) {
        match e {
            Event::Edge(dt) => {
                host += i64::from(*dt);
                model.on_pps_edge(host);
            }
            Event::Zda {
                dt,
                h,
                m,
                s,
                cs,
                day,
                month,
                year,
            } => {
                host += i64::from(*dt);
                let body =
                    format!("GPZDA,{h:02}{m:02}{s:02}.{cs:02},{day:02},{month:02},{year:04},00,00");
                feed_line(&mut model, &encode_sentence(&body), host);
            }
            Event::Gga {
                dt,
                h,
                m,
                s,
                quality,
            } => {
                host += i64::from(*dt);
                let body = format!(
                    "GPGGA,{h:02}{m:02}{s:02}.00,4807.038,N,01131.000,E,{},08,0.9,545.4,M,46.9,M,,",
                    quality % 10
                );
                feed_line(&mut model, &encode_sentence(&body), host);
            }
            Event::Rmc {
                dt,
                h,
                m,
                s,
                day,
                month,
                year,
                valid,
            } => {
                host += i64::from(*dt);
                let body = format!(
                    "GPRMC,{h:02}{m:02}{s:02}.00,{},4807.038,N,01131.000,E,022.4,084.4,{day:02}{month:02}{year:02},003.1,W",
                    if *valid { 'A' } else { 'V' }
                );
                feed_line(&mut model, &encode_sentence(&body), host);
            }
            Event::Raw { dt, line } => {
                host += i64::from(*dt);
                feed_line(&mut model, line, host);
            }
            Event::Jump(dt) => host += i64::from(*dt),
            Event::Status(dt) => {
                host += i64::from(*dt);
                let _ = model.status(host);
                let _ = model.offset_stats();
                let _ = model.utc_unix_ns_at(host);
            }
        }
        model.advance(host);
        while model.pop_fix().is_some() {}
    }
    let _ = model.stats();
});
