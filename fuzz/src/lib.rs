//! Shared helpers of the fuzz targets: arbitrary chunking of a byte stream, and the
//! structure-aware RXP stream generator (`rxp_gen`) used by the scanner-decoder and assembler
//! targets and by `lockstat`.
#![forbid(unsafe_code)]

pub mod rxp_gen;

/// Splits `data` into a chunk plan and the stream: the first byte `h` gives `h % 8` chunk
/// lengths in the following bytes (each `b + 1`, times 64 when `h & 8`); the stream is then cut
/// cyclically into chunks of those lengths (one chunk of everything when there are none).
pub fn chunk_plan(data: &[u8]) -> (Vec<usize>, &[u8]) {
    let Some((&h, rest)) = data.split_first() else {
        return (Vec::new(), data);
    };
    let n = usize::from(h % 8).min(rest.len());
    let scale = if h & 8 != 0 { 64 } else { 1 };
    let lens = rest[..n]
        .iter()
        .map(|&b| (usize::from(b) + 1) * scale)
        .collect();
    (lens, &rest[n..])
}

/// Iterates over `stream` in chunks of the cyclic `lens` (all at once when empty).
pub fn chunks<'a>(lens: &'a [usize], stream: &'a [u8]) -> impl Iterator<Item = &'a [u8]> + 'a {
    let mut at = 0;
    let mut k = 0;
    std::iter::from_fn(move || {
        if at >= stream.len() {
            return None;
        }
        let len = if lens.is_empty() {
            stream.len()
        } else {
            lens[k % lens.len()]
        };
        k += 1;
        let end = (at + len).min(stream.len());
        let chunk = &stream[at..end];
        at = end;
        Some(chunk)
    })
}

/// The survey input of a station file and observation rows, rows without a setup given to
/// its first one (as `onesite survey` does for a single-setup file); `None` without setups.
pub fn survey_input(
    file: onesite::survey_io::StationFile,
    mut rows: Vec<onesite::survey_io::ObservationRow>,
) -> Option<onesite::survey_io::SurveyInput> {
    let first = file.setups.first()?.setup.name().to_string();
    for row in &mut rows {
        if row.setup.is_none() {
            row.setup = Some(first.clone());
        }
    }
    Some(onesite::survey_io::SurveyInput {
        station_path: std::path::PathBuf::from("station.toml"),
        setups: file.setups,
        frame: file.frame,
        obs_paths: vec![std::path::PathBuf::from("obs")],
        rows,
    })
}

/// Reduces observation rows (of any file type) against the example station file
/// (`config/survey/two_setups.toml`); errors are rendered as the user would see them.
pub fn reduce_against_example(rows: Vec<onesite::survey_io::ObservationRow>) {
    const STATION: &str = include_str!("../../config/survey/two_setups.toml");
    let station = std::path::Path::new("station.toml");
    let Ok(file) = onesite::survey_io::parse_station_file(STATION, station) else {
        return;
    };
    if let Some(input) = survey_input(file, rows) {
        if let Err(e) = onesite::survey_io::reduce(&input) {
            let _ = e.to_string();
        }
    }
}

/// Text of `data` when it is UTF-8, else its lossy form (the parsers take `&str`; the
/// binaries read files with `read_to_string`, which refuses non-UTF-8 before the parser).
pub fn text(data: &[u8]) -> String {
    String::from_utf8_lossy(data).into_owned()
}
