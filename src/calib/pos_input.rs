//! POS LV recordings (`pos.bin`, the raw `$GRP` byte stream) to the plain records of the stop
//! solution: Group 1 (navigation), Group 2 (RMS errors) and Group 7 (time sync), in GPS time,
//! with the GPS week from Group 3 (or given).

use bytes::BytesMut;
use nalgebra::Vector3;
use onesite_core::{GpsTime, GpsTimeError};
use onesite_poslv::{Frame, Framer, Group, TimeBase, TimeDistance};

use super::stop::{NavRecord, PerformanceRecord, PosRecords, TimeSyncRecord};

/// Counts of what the conversion kept and dropped.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PosInputStats {
    /// Frames decoded.
    pub frames: u64,
    /// Frames the framer rejected (bad checksum, garbage...).
    pub bad_frames: u64,
    /// Groups dropped: no GPS or UTC time tag, a time outside the week before to the week
    /// after the recording's week, or (Groups 1/2/7) a field invalid.
    pub dropped: u64,
    /// The GPS week used.
    pub week: Option<u32>,
    /// The POS's identity: the system version string of the first Group 99 (model, version,
    /// serial...), when the recording has one.
    pub system_version: Option<String>,
}

/// Errors converting a POS recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PosInputError {
    /// No week was given and no Group 3 carried one.
    #[error("no GPS week: no Group 3 with a week number in the recording; give the week")]
    NoWeek,
    /// The week (given or from Group 3) is outside the range GPS time is kept in.
    #[error("GPS week {week} cannot be used: {source}")]
    Week {
        /// The week.
        week: u32,
        /// Why.
        source: GpsTimeError,
    },
}

/// The GPS time of a frame's time tags: Time 1 or Time 2 in GPS seconds of week, or in UTC
/// seconds of week plus the GPS-UTC offset. A tag whose seconds are not within a week counts
/// as absent.
fn frame_time(td: &TimeDistance, week: u32, gps_minus_utc_s: Option<f64>) -> Option<GpsTime> {
    for tag in [td.time1, td.time2] {
        // Seconds of week, so within one week (a second's margin): a tag far outside carried
        // the time by weeks (1e8 s: 165 weeks).
        let Some(s) = tag.seconds.filter(|s| (-1.0..=604_801.0).contains(s)) else {
            continue;
        };
        match tag.base {
            TimeBase::GpsSecondsOfWeek => {
                if let Ok(t) = GpsTime::try_from_week_sow(week, s) {
                    return Some(t);
                }
            }
            TimeBase::UtcSecondsOfWeek => {
                if let Some(t) =
                    gps_minus_utc_s.and_then(|off| GpsTime::try_from_week_sow(week, s + off).ok())
                {
                    return Some(t);
                }
            }
            _ => {}
        }
    }
    None
}

/// [`pos_records_from_bytes`] with the recording's own Group 3 week, and `fallback_week` only
/// when no Group 3 carries one: how the daemon and a session's replay decode a stop's POS
/// bytes (the week the daemon knows when a stop ends may be the one after a rollover that the
/// bytes began before: given as an override, it put every time of that week a week late).
pub fn pos_records_own_week(
    bytes: &[u8],
    fallback_week: Option<u32>,
) -> Result<(PosRecords, PosInputStats), PosInputError> {
    match pos_records_from_bytes(bytes, None) {
        Err(PosInputError::NoWeek) => pos_records_from_bytes(bytes, fallback_week),
        other => other,
    }
}

/// Most seconds between the first two timed frames that place the recording in time: a
/// first frame further from the next one (a wild tag) does not anchor it.
const ANCHOR_STEP_S: f64 = 10.0;

/// Index of the first timed frame within [`ANCHOR_STEP_S`] of the next timed one (the first
/// timed frame when no two are), or `times.len()` when none is timed.
fn anchor_frame(times: &[Option<GpsTime>]) -> usize {
    let timed: Vec<(usize, GpsTime)> = times
        .iter()
        .enumerate()
        .filter_map(|(k, t)| t.map(|t| (k, t)))
        .collect();
    timed
        .windows(2)
        .find(|w| {
            GpsTime::nearest_with_sow(w[0].1, w[1].1.sow_s())
                .is_ok_and(|next| next.seconds_since(w[0].1).abs() <= ANCHOR_STEP_S)
        })
        .or(timed.first().map(std::slice::from_ref))
        .map_or(times.len(), |w| w[0].0)
}

/// Decodes a whole POS recording. `week` overrides the week of Group 3 (the first Group 3
/// whose week GPS time can hold); it is the week of the recording's first frames.
pub fn pos_records_from_bytes(
    bytes: &[u8],
    week: Option<u32>,
) -> Result<(PosRecords, PosInputStats), PosInputError> {
    let mut framer = Framer::new();
    let mut buf = BytesMut::from(bytes);
    let mut frames = Vec::new();
    let mut stats = PosInputStats::default();
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(Some(Frame::Group(g))) => {
                stats.frames += 1;
                frames.push(g);
            }
            Ok(Some(Frame::Message(_))) => stats.frames += 1,
            Ok(None) => break,
            Err(_) => stats.bad_frames += 1,
        }
    }
    // Week and leap seconds from the first Group 3 that has them.
    let mut gps_minus_utc = None;
    let mut g3_week = None;
    let mut g3_bad_week = None;
    for f in &frames {
        if let Group::PrimaryGnssStatus(g) = &f.group {
            match g.gps_utc_week.filter(|&w| w > 0) {
                Some(w) if g3_week.is_none() && GpsTime::try_from_week_sow(w, 0.0).is_ok() => {
                    g3_week = Some(w)
                }
                Some(w) if g3_bad_week.is_none() => g3_bad_week = Some(w),
                _ => {}
            }
            if gps_minus_utc.is_none() {
                gps_minus_utc = g.gps_utc_time_offset_s;
            }
        }
        if let Group::Versions(v) = &f.group {
            let text = v
                .system_version
                .trim_matches(|c: char| c == '\0' || c.is_whitespace());
            if stats.system_version.is_none() && !text.is_empty() {
                stats.system_version = Some(text.to_owned());
            }
        }
    }
    // A Group 3 week GPS time cannot hold is passed over for a later one; with none other it
    // is refused with its number below.
    let week = week
        .or(g3_week)
        .or(g3_bad_week)
        .ok_or(PosInputError::NoWeek)?;
    GpsTime::try_from_week_sow(week, 0.0).map_err(|source| PosInputError::Week { week, source })?;
    stats.week = Some(week);

    let times: Vec<Option<GpsTime>> = frames
        .iter()
        .map(|f| frame_time(&f.time, week, gps_minus_utc))
        .collect();
    let anchor = anchor_frame(&times);
    let anchor_time = times.get(anchor).copied().flatten();
    let mut out = PosRecords::default();
    let mut last: Option<GpsTime> = None;
    for (k, f) in frames.iter().enumerate() {
        // Frames before the anchor are placed near it, and do not move the reference: a wild
        // first tag costs its own frame, not the week of every frame after it.
        let reference = if k < anchor { anchor_time } else { last };
        let Some(mut t) = times[k] else {
            if matches!(
                f.group,
                Group::NavSolution(_) | Group::NavPerformance(_) | Group::PpsTimeRecovery(_)
            ) {
                stats.dropped += 1;
            }
            continue;
        };
        // Week rollover inside the recording: keep times near the previous one, but within
        // the week before and the week after the recording's week, so that tags stepping just
        // under half a week at a time cannot walk the times away week after week.
        if let Some(prev) = reference {
            match GpsTime::nearest_with_sow(prev, t.sow_s()) {
                Ok(near)
                    if (week.saturating_sub(1)..=week.saturating_add(1)).contains(&near.week()) =>
                {
                    t = near
                }
                _ => {
                    stats.dropped += 1;
                    continue;
                }
            }
        }
        if k >= anchor {
            last = Some(t);
        }
        match &f.group {
            Group::NavSolution(n) => {
                let rec = (|| {
                    Some(NavRecord {
                        time: t,
                        lat_rad: n.latitude_deg?.to_radians(),
                        lon_rad: n.longitude_deg?.to_radians(),
                        alt_m: n.altitude_m?,
                        roll_rad: n.roll_deg?.to_radians(),
                        pitch_rad: n.pitch_deg?.to_radians(),
                        heading_rad: n.heading_deg?.to_radians(),
                        // Not available (or NaN): unknown, so not proof of standing still;
                        // infinite, as the daemon's stop detector takes it.
                        speed_m_s: n
                            .speed_m_s
                            .filter(|v| v.is_finite())
                            .map_or(f64::INFINITY, f64::from),
                        alignment: n.alignment_status.unwrap_or(u8::MAX),
                    })
                })();
                match rec {
                    Some(r) => out.nav.push(r),
                    None => stats.dropped += 1,
                }
            }
            Group::NavPerformance(p) => {
                let rec = (|| {
                    Some(PerformanceRecord {
                        time: t,
                        position_rms_ned_m: Vector3::new(
                            f64::from(p.north_position_rms_m?),
                            f64::from(p.east_position_rms_m?),
                            f64::from(p.down_position_rms_m?),
                        ),
                        attitude_rms_rad: Vector3::new(
                            f64::from(p.roll_rms_deg?).to_radians(),
                            f64::from(p.pitch_rms_deg?).to_radians(),
                            f64::from(p.heading_rms_deg?).to_radians(),
                        ),
                    })
                })();
                match rec {
                    Some(r) => out.performance.push(r),
                    None => stats.dropped += 1,
                }
            }
            Group::PpsTimeRecovery(p) => out.time_sync.push(TimeSyncRecord {
                time: t,
                status: p.time_sync_status.unwrap_or(u8::MAX),
            }),
            _ => {}
        }
    }
    out.nav.sort_by_key(|r| r.time);
    out.performance.sort_by_key(|r| r.time);
    out.time_sync.sort_by_key(|r| r.time);
    stats.bad_frames = stats.bad_frames.max(framer.stats().rejected.total());
    Ok((out, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use onesite_poslv::groups::{NavPerformance, NavSolution, PpsTimeRecovery, PrimaryGnssStatus};
    use onesite_poslv::{encode_group, DistanceKind, DistanceTag, TimeTag};

    fn td(sow: f64, base: TimeBase) -> TimeDistance {
        TimeDistance {
            time1: TimeTag {
                base,
                seconds: Some(sow),
            },
            time2: TimeTag::pos(1000.0),
            distance: DistanceTag {
                kind: DistanceKind::NotApplicable,
                metres: Some(0.0),
            },
        }
    }

    #[test]
    fn groups_become_records_in_gps_time() {
        let mut bytes = Vec::new();
        let g3 = PrimaryGnssStatus {
            gps_utc_week: Some(2400),
            gps_utc_time_offset_s: Some(18.0),
            ..PrimaryGnssStatus::default()
        };
        bytes.extend_from_slice(
            &encode_group(
                &Group::PrimaryGnssStatus(g3),
                &td(100.0, TimeBase::GpsSecondsOfWeek),
            )
            .unwrap(),
        );
        let nav = NavSolution {
            latitude_deg: Some(30.0),
            longitude_deg: Some(114.0),
            altitude_m: Some(20.0),
            roll_deg: Some(1.0),
            pitch_deg: Some(-2.0),
            heading_deg: Some(359.5),
            speed_m_s: Some(0.01),
            alignment_status: Some(0),
            ..NavSolution::default()
        };
        bytes.extend_from_slice(
            &encode_group(
                &Group::NavSolution(nav),
                &td(100.5, TimeBase::GpsSecondsOfWeek),
            )
            .unwrap(),
        );
        bytes.extend_from_slice(b"garbage$GRP");
        // UTC-tagged: 18 s added.
        bytes.extend_from_slice(
            &encode_group(
                &Group::NavSolution(nav),
                &td(83.0, TimeBase::UtcSecondsOfWeek),
            )
            .unwrap(),
        );
        let perf = NavPerformance {
            north_position_rms_m: Some(0.02),
            east_position_rms_m: Some(0.03),
            down_position_rms_m: Some(0.05),
            roll_rms_deg: Some(0.005),
            pitch_rms_deg: Some(0.006),
            heading_rms_deg: Some(0.02),
            ..NavPerformance::default()
        };
        bytes.extend_from_slice(
            &encode_group(
                &Group::NavPerformance(perf),
                &td(101.0, TimeBase::GpsSecondsOfWeek),
            )
            .unwrap(),
        );
        let pps = PpsTimeRecovery {
            pps_count: Some(5),
            time_sync_status: Some(2),
        };
        bytes.extend_from_slice(
            &encode_group(
                &Group::PpsTimeRecovery(pps),
                &td(101.0, TimeBase::GpsSecondsOfWeek),
            )
            .unwrap(),
        );
        // A navigation record with POS time only is dropped.
        let mut pos_only = td(0.0, TimeBase::PosTime);
        pos_only.time1 = TimeTag::pos(1.0);
        bytes.extend_from_slice(&encode_group(&Group::NavSolution(nav), &pos_only).unwrap());

        let (rec, stats) = pos_records_from_bytes(&bytes, None).unwrap();
        assert_eq!(stats.week, Some(2400));
        assert_eq!(stats.dropped, 1);
        assert_eq!(rec.nav.len(), 2);
        assert_eq!(rec.nav[0].time, GpsTime::from_week_sow(2400, 100.5));
        assert_eq!(rec.nav[1].time, GpsTime::from_week_sow(2400, 101.0));
        assert!((rec.nav[0].heading_rad - 359.5f64.to_radians()).abs() < 1e-12);
        assert_eq!(rec.performance.len(), 1);
        assert!((rec.performance[0].position_rms_ned_m.y - 0.03).abs() < 1e-7);
        assert_eq!(rec.time_sync[0].status, 2);
        let (rec, _) = pos_records_from_bytes(&bytes, Some(2401)).unwrap();
        assert_eq!(rec.nav[0].time.week(), 2401);
        assert_eq!(
            pos_records_from_bytes(&bytes[..0], None).unwrap_err(),
            PosInputError::NoWeek
        );
    }

    fn nav() -> NavSolution {
        NavSolution {
            latitude_deg: Some(30.0),
            longitude_deg: Some(114.0),
            altitude_m: Some(20.0),
            roll_deg: Some(1.0),
            pitch_deg: Some(-2.0),
            heading_deg: Some(10.0),
            alignment_status: Some(0),
            ..NavSolution::default()
        }
    }

    fn g3(week: u32, offset_s: f64) -> Vec<u8> {
        g3_at(week, offset_s, 1.0)
    }

    /// Group 1 records at these GPS seconds of week, one after the other.
    fn navs(sows: &[f64]) -> Vec<u8> {
        let mut bytes = Vec::new();
        for &sow in sows {
            bytes.extend_from_slice(
                &encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap(),
            );
        }
        bytes
    }

    fn g3_at(week: u32, offset_s: f64, sow: f64) -> Vec<u8> {
        let g = PrimaryGnssStatus {
            gps_utc_week: Some(week),
            gps_utc_time_offset_s: Some(offset_s),
            ..PrimaryGnssStatus::default()
        };
        encode_group(
            &Group::PrimaryGnssStatus(g),
            &td(sow, TimeBase::GpsSecondsOfWeek),
        )
        .unwrap()
        .to_vec()
    }

    #[test]
    fn a_wire_week_beyond_the_range_is_refused_with_its_number() {
        // Issue 10/16: week >= 15,251 overflowed `week * NS_PER_WEEK`.
        // (u32::MAX is the field's "not available" value: no week.)
        for week in [15_251, u32::from(u16::MAX), u32::MAX - 1] {
            let err = pos_records_from_bytes(&g3(week, 18.0), None).unwrap_err();
            assert!(
                matches!(err, PosInputError::Week { week: w, .. } if w == week),
                "{err}"
            );
            assert!(err.to_string().contains(&week.to_string()));
        }
        // Given by the user: the same check.
        assert!(matches!(
            pos_records_from_bytes(&g3(2400, 18.0), Some(u32::MAX)),
            Err(PosInputError::Week { .. })
        ));
    }

    #[test]
    fn huge_or_nan_seconds_drop_the_record_and_keep_the_rest() {
        let mut bytes = g3(2400, f64::NAN);
        for sow in [100.0, 1e300, f64::INFINITY, 101.0] {
            bytes.extend_from_slice(
                &encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap(),
            );
        }
        // UTC-tagged with a NaN GPS-UTC offset: no time.
        bytes.extend_from_slice(
            &encode_group(
                &Group::NavSolution(nav()),
                &td(50.0, TimeBase::UtcSecondsOfWeek),
            )
            .unwrap(),
        );
        let (rec, stats) = pos_records_from_bytes(&bytes, None).unwrap();
        let times: Vec<f64> = rec.nav.iter().map(|n| n.time.sow_s()).collect();
        assert_eq!(times, vec![100.0, 101.0]);
        assert_eq!(stats.dropped, 3);
    }

    #[test]
    fn week_rollover_inside_a_recording_moves_to_the_next_week() {
        let mut bytes = g3_at(2400, 18.0, 604_798.0);
        for sow in [604_799.0, 0.5] {
            bytes.extend_from_slice(
                &encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap(),
            );
        }
        let (rec, _) = pos_records_from_bytes(&bytes, None).unwrap();
        assert_eq!(rec.nav[0].time, GpsTime::from_week_sow(2400, 604_799.0));
        assert_eq!(rec.nav[1].time, GpsTime::from_week_sow(2401, 0.5));
    }

    /// Bytes that began before a rollover, decoded with the week the daemon knew after it:
    /// the recording's own Group 3 week places them (before, the given week put the first
    /// frames a week late and the window check then dropped the rest).
    #[test]
    fn a_stops_bytes_across_a_rollover_keep_their_own_week_over_the_daemons() {
        let mut bytes = g3_at(2400, 18.0, 604_798.0);
        bytes.extend_from_slice(&navs(&[604_799.0, 0.5]));
        let (rec, stats) = pos_records_own_week(&bytes, Some(2401)).unwrap();
        assert_eq!(stats.week, Some(2400));
        assert_eq!(rec.nav[0].time, GpsTime::from_week_sow(2400, 604_799.0));
        assert_eq!(rec.nav[1].time, GpsTime::from_week_sow(2401, 0.5));
        // Without any Group 3 the week given is taken.
        let nav_only = &bytes[g3_at(2400, 18.0, 604_798.0).len()..];
        let (rec, stats) = pos_records_own_week(nav_only, Some(2401)).unwrap();
        assert_eq!(stats.week, Some(2401));
        assert_eq!(rec.nav[0].time, GpsTime::from_week_sow(2401, 604_799.0));
    }

    /// One frame with a wild but checksum-valid time tag at the start costs that frame, not
    /// the recording (before, it anchored the times 165 weeks away and every good frame after
    /// it was dropped); a first Group 3 with a week GPS time cannot hold is passed over.
    #[test]
    fn a_wild_first_time_tag_or_week_costs_that_frame_only() {
        let mut bytes = g3_at(60_000, 18.0, 99.0);
        bytes.extend_from_slice(&g3_at(2400, 18.0, 99.5));
        // Out of a week: no time. In the week but 3.5 days from the rest: placed near them,
        // not their anchor.
        bytes.extend_from_slice(&navs(&[1e8, 400_000.0, 100.0, 100.5, 101.0]));
        let wild_first = &bytes[2 * g3_at(2400, 18.0, 0.0).len()..];
        for input in [&bytes[..], wild_first] {
            let (rec, stats) = pos_records_from_bytes(input, Some(2400)).unwrap();
            let times: Vec<GpsTime> = rec.nav.iter().map(|n| n.time).collect();
            // 400,000 s is nearest to 100 s in the week before.
            assert_eq!(
                times,
                [
                    (2399, 400_000.0),
                    (2400, 100.0),
                    (2400, 100.5),
                    (2400, 101.0)
                ]
                .map(|(w, s)| GpsTime::from_week_sow(w, s)),
                "{stats:?}"
            );
            assert_eq!(stats.dropped, 1, "{stats:?}");
        }
        let (_, stats) = pos_records_from_bytes(&bytes, None).unwrap();
        assert_eq!(stats.week, Some(2400));
    }

    #[test]
    fn time_tags_cannot_walk_beyond_the_week_after_the_recordings_week() {
        // Steps of 250,000 s, each the nearest way forward: 2400 -> 2401 -> 2402 ...
        let mut bytes = g3_at(2400, 18.0, 0.0);
        let sows = [
            250_000.0, 500_000.0, 145_200.0, 395_200.0, 40_400.0, 290_400.0, 540_400.0,
        ];
        for sow in sows {
            bytes.extend_from_slice(
                &encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap(),
            );
        }
        let (rec, stats) = pos_records_from_bytes(&bytes, None).unwrap();
        let weeks: Vec<u32> = rec.nav.iter().map(|n| n.time.week()).collect();
        // 40,400 s would be in week 2402: dropped; the next two are nearest to 2401's last.
        assert_eq!(weeks, vec![2400, 2400, 2401, 2401, 2401, 2401]);
        assert_eq!(stats.dropped, 1);
    }

    #[test]
    fn navigation_without_group_3_needs_the_week_given() {
        let mut bytes = Vec::new();
        for sow in [100.0, 100.5] {
            bytes.extend_from_slice(
                &encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap(),
            );
        }
        // A Group 3 without a week (0 = unknown on the wire) does not give one either.
        bytes.extend_from_slice(&g3(0, 18.0));
        assert_eq!(
            pos_records_from_bytes(&bytes, None).unwrap_err(),
            PosInputError::NoWeek
        );
        let (rec, stats) = pos_records_from_bytes(&bytes, Some(2400)).unwrap();
        assert_eq!(stats.week, Some(2400));
        assert_eq!(rec.nav.len(), 2);
        assert_eq!(rec.nav[1].time, GpsTime::from_week_sow(2400, 100.5));
    }

    #[test]
    fn a_frame_with_a_bad_checksum_is_counted_and_costs_only_itself() {
        let mut bytes = g3(2400, 18.0);
        let mut frames = Vec::new();
        for sow in [100.0, 100.5, 101.0] {
            frames.push(
                encode_group(
                    &Group::NavSolution(nav()),
                    &td(sow, TimeBase::GpsSecondsOfWeek),
                )
                .unwrap()
                .to_vec(),
            );
        }
        // The middle frame's first data byte changed: its checksum no longer sums to zero.
        frames[1][10] ^= 0x40;
        for f in &frames {
            bytes.extend_from_slice(f);
        }
        let (rec, stats) = pos_records_from_bytes(&bytes, None).unwrap();
        assert_eq!(stats.bad_frames, 1);
        assert_eq!(stats.frames, 3);
        let times: Vec<f64> = rec.nav.iter().map(|n| n.time.sow_s()).collect();
        assert_eq!(times, vec![100.0, 101.0]);
    }

    #[test]
    fn a_speed_not_available_or_nan_is_not_taken_as_standing_still() {
        let mut bytes = g3(2400, 18.0);
        for (sow, speed) in [(100.0, Some(0.01)), (100.5, None), (101.0, Some(f32::NAN))] {
            let n = NavSolution {
                speed_m_s: speed,
                ..nav()
            };
            bytes.extend_from_slice(
                &encode_group(&Group::NavSolution(n), &td(sow, TimeBase::GpsSecondsOfWeek))
                    .unwrap(),
            );
        }
        let (rec, _) = pos_records_from_bytes(&bytes, None).unwrap();
        let speeds: Vec<f64> = rec.nav.iter().map(|n| n.speed_m_s).collect();
        assert_eq!(speeds[0], f64::from(0.01f32));
        assert_eq!(&speeds[1..], &[f64::INFINITY, f64::INFINITY]);
    }
}
