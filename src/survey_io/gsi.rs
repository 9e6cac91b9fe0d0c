//! Leica GSI-8 and GSI-16 total-station files (`../shared/reference/leica-gsi.md`; Leica
//! TPS1100 user manual, "Data format").
//!
//! A line is a block of words. GSI-8 words are 16 characters: word index (WI, 2 digits),
//! additional information (4: for WI 11 the block number, otherwise position 6 is the
//! **unit digit**), sign, 8 data characters, a blank. GSI-16 blocks begin with `*` and carry 16
//! data characters (24-character words). The data has no decimal point: the unit digit places
//! it.
//!
//! Words used: 11 point id (leading zeros dropped), 21 horizontal circle, 22 vertical angle
//! (taken as the zenith angle, the instrument's default V), 31 slope distance (or 32
//! horizontal distance), 87 reflector height (0 when absent). A block with a distance is an
//! observation and needs 11, 21 and 22; a block without a distance (angles only, station or
//! code blocks) gives no position and is skipped. Other word indices are checked for shape
//! and ignored. Units: 0 m (last digit 1 mm), 1 international feet (1/1000 ft), 2 gon (400 per
//! turn, 5 decimals), 3 decimal degrees (5 decimals), 4 sexagesimal DDD.MMSSS (last digit
//! 0.1"), 5 mil (6400 per turn, last digit 1/10000 mil, as the TPS1100 manual tabulates),
//! 6 m (1/10 mm), 7 international feet (1/10000 ft), 8 m (1/100 mm).
//!
//! Every error names the file, the line and the word (its position in the block and its
//! text).
//!
//! Hand-written: no maintained Rust crate reads GSI.

use std::path::{Path, PathBuf};

use onesite_core::survey::{Distance, Observation};

use super::{ObservationRow, SurveyFileError};

/// One international foot, m.
const FOOT_M: f64 = 0.3048;

/// Whether a file is GSI: a `.gsi` extension, or a first non-blank line that starts like a
/// GSI word (`*` for GSI-16, then two digits of word index, four characters, a sign).
pub fn is_gsi(text: &str, path: &Path) -> bool {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gsi"))
    {
        return true;
    }
    let Some(first) = text.lines().find(|l| !l.trim().is_empty()) else {
        return false;
    };
    let b = first.strip_prefix('*').unwrap_or(first).as_bytes();
    b.len() >= 8 && b[0].is_ascii_digit() && b[1].is_ascii_digit() && matches!(b[6], b'+' | b'-')
}

struct Word<'a> {
    /// Position in the block, 1-based.
    pos: usize,
    text: &'a str,
    wi: u8,
    info: &'a [u8],
    negative: bool,
    data: &'a str,
}

struct Block<'a> {
    path: &'a Path,
    line: usize,
}

impl Block<'_> {
    fn err(&self, pos: usize, text: &str, message: impl Into<String>) -> SurveyFileError {
        SurveyFileError::GsiWord {
            path: self.path.to_path_buf(),
            line: self.line,
            word: pos,
            text: text.trim_end().to_string(),
            message: message.into(),
        }
    }

    /// Splits the block into words of `width` characters (the last may lack its blank).
    fn words<'t>(&self, body: &'t str, width: usize) -> Result<Vec<Word<'t>>, SurveyFileError> {
        let mut out = Vec::new();
        let bytes = body.as_bytes();
        let mut start = 0;
        while start < bytes.len() {
            let pos = out.len() + 1;
            let end = (start + width).min(bytes.len());
            let text = body.get(start..end).ok_or_else(|| {
                self.err(
                    pos,
                    &String::from_utf8_lossy(&bytes[start..end]),
                    "not ASCII",
                )
            })?;
            start = end;
            if text.trim().is_empty() {
                break; // trailing blanks
            }
            if !text.is_ascii() {
                return Err(self.err(pos, text, "not ASCII"));
            }
            if text.len() < width - 1 {
                return Err(self.err(
                    pos,
                    text,
                    format!(
                        "{} characters where words are {width} ({} data characters and a blank)",
                        text.len(),
                        width - 8
                    ),
                ));
            }
            let b = text.as_bytes();
            if text.len() == width && b[width - 1] != b' ' {
                return Err(self.err(pos, text, "no blank after the word"));
            }
            if !(b[0].is_ascii_digit() && b[1].is_ascii_digit()) {
                return Err(self.err(pos, text, "the word index (positions 1-2) is not 2 digits"));
            }
            let negative = match b[6] {
                b'+' => false,
                b'-' => true,
                _ => return Err(self.err(pos, text, "position 7 is not a sign (+ or -)")),
            };
            out.push(Word {
                pos,
                text,
                wi: (b[0] - b'0') * 10 + (b[1] - b'0'),
                info: &b[2..6],
                negative,
                data: &text[7..width - 1],
            });
        }
        Ok(out)
    }

    fn digits(&self, w: &Word<'_>) -> Result<f64, SurveyFileError> {
        let d = w.data.trim_start();
        if d.is_empty() || !d.bytes().all(|c| c.is_ascii_digit()) {
            return Err(self.err(w.pos, w.text, format!("data `{}` is not digits", w.data)));
        }
        let v: u64 = d
            .parse()
            .map_err(|_| self.err(w.pos, w.text, "data out of range"))?;
        Ok(if w.negative { -(v as f64) } else { v as f64 })
    }

    fn unit(&self, w: &Word<'_>) -> u8 {
        w.info[3]
    }

    /// An angle word in degrees.
    fn angle_deg(&self, w: &Word<'_>) -> Result<f64, SurveyFileError> {
        let v = self.digits(w)?;
        Ok(match self.unit(w) {
            b'2' => v / 1e5 * 0.9,
            b'3' => v / 1e5,
            b'4' => {
                let a = v.abs();
                let deg = (a / 1e5).floor();
                let min = ((a / 1e3).floor() % 100.0).round();
                let sec = (a % 1e3) / 10.0;
                if min >= 60.0 || sec >= 60.0 {
                    return Err(self.err(
                        w.pos,
                        w.text,
                        format!("sexagesimal DDD.MMSSS with {min} minutes and {sec} seconds"),
                    ));
                }
                (deg + min / 60.0 + sec / 3600.0).copysign(v)
            }
            b'5' => v / 1e4 * 360.0 / 6400.0,
            u => {
                return Err(self.err(
                    w.pos,
                    w.text,
                    format!(
                        "unit digit `{}` (position 6) is not an angle unit (2 gon, 3 deg, 4 DDD.MMSSS, 5 mil)",
                        u as char
                    ),
                ))
            }
        })
    }

    /// A length word in metres.
    fn length_m(&self, w: &Word<'_>) -> Result<f64, SurveyFileError> {
        let v = self.digits(w)?;
        Ok(match self.unit(w) {
            b'0' => v / 1e3,
            b'1' => v / 1e3 * FOOT_M,
            b'6' => v / 1e4,
            b'7' => v / 1e4 * FOOT_M,
            b'8' => v / 1e5,
            u => {
                return Err(self.err(
                    w.pos,
                    w.text,
                    format!(
                        "unit digit `{}` (position 6) is not a length unit (0 m, 1 ft, 6 m/10, 7 ft/10, 8 m/100)",
                        u as char
                    ),
                ))
            }
        })
    }
}

/// Parses a GSI file's text into observation rows (no `setup`: assigned as for a CSV without
/// that column); `path` names it in errors.
pub fn parse_gsi(text: &str, path: &Path) -> Result<Vec<ObservationRow>, SurveyFileError> {
    let mut rows = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if line.trim().is_empty() {
            continue;
        }
        let block = Block { path, line: i + 1 };
        let (body, width) = match line.strip_prefix('*') {
            Some(b) => (b, 24),
            None => (line, 16),
        };
        let words = block.words(body, width)?;
        let find = |wi: u8| -> Result<Option<&Word<'_>>, SurveyFileError> {
            let mut it = words.iter().filter(|w| w.wi == wi);
            let first = it.next();
            if let Some(second) = it.next() {
                return Err(block.err(
                    second.pos,
                    second.text,
                    format!("word index {wi} given twice in the block"),
                ));
            }
            Ok(first)
        };
        let (id, hz, v) = (find(11)?, find(21)?, find(22)?);
        let (slope, horiz, reflector) = (find(31)?, find(32)?, find(87)?);
        // Check the shape of the values even where the block is skipped.
        let hz_deg = hz.map(|w| block.angle_deg(w)).transpose()?;
        let zenith_deg = v.map(|w| block.angle_deg(w)).transpose()?;
        let slope_m = slope.map(|w| block.length_m(w)).transpose()?;
        let horiz_m = horiz.map(|w| block.length_m(w)).transpose()?;
        let reflector_m = reflector.map(|w| block.length_m(w)).transpose()?;
        let distance = match (slope_m, horiz_m) {
            (Some(s), _) => Distance::SlantM(s),
            (None, Some(d)) => Distance::HorizontalM(d),
            (None, None) => continue, // no position: angles only, station or code block
        };
        let missing = |what: &str| SurveyFileError::Malformed {
            path: path.to_path_buf(),
            line: i + 1,
            message: format!("the block has a distance but no word {what}"),
        };
        let id = id.ok_or_else(|| missing("11 (point id)"))?;
        let hz_deg = hz_deg.ok_or_else(|| missing("21 (horizontal circle)"))?;
        let zenith_deg = zenith_deg.ok_or_else(|| missing("22 (vertical angle)"))?;
        let name = id.data.trim().trim_start_matches('0');
        let name = if name.is_empty() && !id.data.trim().is_empty() {
            "0"
        } else {
            name
        };
        if name.is_empty() {
            return Err(block.err(id.pos, id.text, "empty point id"));
        }
        rows.push(ObservationRow {
            path: PathBuf::from(path),
            line: i + 1,
            id: name.to_string(),
            setup: None,
            observation: Observation {
                hz_rad: hz_deg.to_radians(),
                zenith_rad: zenith_deg.to_radians(),
                distance,
                target_height_m: reflector_m.unwrap_or(0.0),
            },
        });
    }
    Ok(rows)
}
