//! The encoder's planning of packed groups: how many shots or echoes one key + frame pair can
//! carry (every difference must fit its field), and their frame payload.

use crate::bits::BitWriter;
use crate::packet::packed::{
    encode_echo_frame, encode_shot_frame, EchoDelta, PackedEchoFrame, RawEcho, ShotDelta, ShotStep,
    ShotValues, MAX_ECHO_FRAME_ELEMENTS, MAX_SHOT_FRAME_DELTAS,
};

fn fits_signed(v: i64, width: u32) -> bool {
    let half = 1i64 << (width - 1);
    (-half..half).contains(&v)
}

/// Plans one key + frame group for `shots` (non-empty): how many shots from the start it can
/// carry, and the frame payload for shots 1.. written into `w` (left empty for a lone key).
pub(crate) fn pack_shots(hr: bool, shots: &[ShotValues], w: &mut BitWriter) -> usize {
    w.clear();
    let Some(first) = shots.first() else {
        return 0;
    };
    let Some(second) = shots.get(1) else {
        return 1;
    };
    let mask = if hr { u64::MAX } else { 0xFFFF_FFFF };
    let (dt_bits, ne_base_max) = if hr { (28, 15) } else { (8, 255) };
    let dt = second.systime.wrapping_sub(first.systime) & mask;
    let dl = second.line_angle - first.line_angle;
    let df = second.frame_angle - first.frame_angle;
    if dt >= 1 << dt_bits
        || second.num_echoes > ne_base_max
        || !fits_signed(dl, 16)
        || !fits_signed(df, 16)
    {
        return 1;
    }
    let base = ShotStep {
        systime_diff: dt as u32,
        num_echoes: second.num_echoes,
        line_angle_diff: dl as i16,
        frame_angle_diff: df as i16,
    };
    let systime_bits = if hr { 18 } else { 2 };
    let mut deltas = 0usize;
    let mut prev = *second;
    let mut scratch = [ShotDelta::default(); MAX_SHOT_FRAME_DELTAS];
    for shot in &shots[2..] {
        if deltas == MAX_SHOT_FRAME_DELTAS {
            break;
        }
        // Signed difference of the counters modulo their width.
        let step = shot.systime.wrapping_sub(prev.systime) & mask;
        let step = if hr {
            step as i64
        } else {
            i64::from(step as u32 as i32)
        };
        let d_t = step - i64::from(base.systime_diff);
        let d_l = shot.line_angle - prev.line_angle - i64::from(base.line_angle_diff);
        let d_f = shot.frame_angle - prev.frame_angle - i64::from(base.frame_angle_diff);
        if !fits_signed(d_t, systime_bits)
            || !fits_signed(d_l, 5)
            || !fits_signed(d_f, 5)
            || shot.num_echoes > 15
        {
            break;
        }
        scratch[deltas] = ShotDelta {
            systime: d_t as i32,
            line_angle: d_l as i8,
            frame_angle: d_f as i8,
            num_echoes: shot.num_echoes,
        };
        deltas += 1;
        prev = *shot;
    }
    if !hr && deltas % 2 == 0 {
        // An even count would leave a padding element that reads as one more shot.
        if deltas == 0 {
            return 1;
        }
        deltas -= 1;
    }
    encode_shot_frame(hr, &base, scratch[..deltas].iter(), w);
    2 + deltas
}

/// Plans one key + frame group for `echoes` (non-empty): how many echoes it carries, with the
/// frame payload for echoes 1.. written into `w` (left empty for a lone key).
pub(crate) fn pack_echoes(hr: bool, echoes: &[RawEcho], w: &mut BitWriter) -> usize {
    w.clear();
    let Some(first) = echoes.first() else {
        return 0;
    };
    let l = PackedEchoFrame::layout(hr);
    let mut prev = *first;
    let mut n = 0usize;
    let mut scratch = [EchoDelta::default(); MAX_ECHO_FRAME_ELEMENTS];
    for e in &echoes[1..] {
        if n == MAX_ECHO_FRAME_ELEMENTS {
            break;
        }
        // Differences wrap in the fields' types, as the decoder's sums do.
        let d_r = i64::from(e.range.wrapping_sub(prev.range));
        let d_a = i64::from(e.ampl.wrapping_sub(prev.ampl) as i16);
        let d_x = i64::from(e.refl.wrapping_sub(prev.refl));
        let d_d = i64::from(e.dev.wrapping_sub(prev.dev));
        if !fits_signed(d_r, l[0].1)
            || !fits_signed(d_a, l[1].1)
            || !fits_signed(d_x, l[2].1)
            || e.flags > 15
            || !fits_signed(d_d, l[4].1)
        {
            break;
        }
        scratch[n] = EchoDelta {
            range: d_r as i32,
            ampl: d_a as i16,
            refl: d_x as i16,
            flags: e.flags as u8,
            dev: d_d as i16,
        };
        n += 1;
        prev = *e;
    }
    encode_echo_frame(hr, scratch[..n].iter(), w);
    1 + n
}
