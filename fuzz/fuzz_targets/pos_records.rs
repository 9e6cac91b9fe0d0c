//! A POS LV recording (`pos.bin`) as `onesite calibrate` and `onesite georef` take it: the
//! records in GPS time (the week from Group 3, or from the input's first bytes when the first
//! byte is odd), the stop solution over the whole recording, and the trajectory interpolated at
//! times across it; chunking does not apply (the file is read whole).
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::calib::pos_input::pos_records_from_bytes;
use onesite::calib::{solve_stop, StopLimits};
use onesite::georef::Trajectory;
use onesite_core::GpsTime;

fuzz_target!(|data: &[u8]| {
    let (week, bytes) = match data {
        [h, w0, w1, rest @ ..] if h & 1 == 1 => {
            (Some(u32::from(u16::from_le_bytes([*w0, *w1]))), rest)
        }
        _ => (None, data),
    };
    let (records, _stats) = match pos_records_from_bytes(bytes, week) {
        Ok(r) => r,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let (Some(first), Some(last)) = (
        records.nav.iter().map(|r| r.time).min(),
        records.nav.iter().map(|r| r.time).max(),
    ) else {
        return;
    };
    if let Err(e) = solve_stop(&records, (first, last), &StopLimits::default()) {
        let _ = e.to_string();
    }
    let Ok(mut trajectory) = Trajectory::from_nav(&records.nav, 1.0) else {
        return;
    };
    let span_ns = last.ns().saturating_sub(first.ns());
    for k in 0..=8i64 {
        let t = first.ns().saturating_add(span_ns / 8 * k);
        let _ = trajectory.pose_at(GpsTime::from_ns(t));
    }
    let _ = trajectory.pose_at(GpsTime::from_ns(first.ns().saturating_sub(1)));
});
