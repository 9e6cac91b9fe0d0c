//! What a calibration was made from and judged against, kept in the calibration file for the
//! HTML report (`onesite report`): the input files (size, SHA-256), the stops (GPS time window,
//! scanner identity), the clusters the extraction rejected with the test each failed, and the
//! tolerances of the pass/fail verdicts.
//!
//! Every section is optional in the file (serde defaults): a file written before these existed,
//! or by a writer that could not know a value, still reads, and the report says "not recorded".

use std::io::{self, Read};
use std::path::Path;

use bytes::Bytes;
use onesite_rxp::{Packet, PacketId, RxpFramer};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::extract::{RejectReason, RejectedCluster};

/// Rejected clusters with fewer points than this are speckle: counted per stop, not listed.
pub const LISTED_CLUSTER_MIN_POINTS: usize = 4;

/// `[tolerances]`: the limits of the report's pass/fail verdicts. A site file may give them in
/// its own `[tolerances]` table; absent keys take the defaults.
///
/// The defaults follow `method.md`: a system design accuracy of 5 cm (two sigma) gives 25 mm per
/// lever-arm axis and, over a 50 m range, atan(0.05 / 50) / 2 = 0.03 deg per boresight angle;
/// the paper's transformation residuals were about 6 mm, so 10 mm RMS is the residual limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// Largest accuracy sigma of each lever-arm component (m).
    pub lever_arm_sigma_m: f64,
    /// Largest accuracy sigma of each boresight angle (deg).
    pub boresight_sigma_deg: f64,
    /// Largest RMS of the 3D residuals of the used targets (m).
    pub residual_rms_m: f64,
    /// Fewest targets in the solution (all stops).
    pub min_targets_used: u32,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            lever_arm_sigma_m: 0.025,
            boresight_sigma_deg: 0.03,
            residual_rms_m: 0.010,
            min_targets_used: 6,
        }
    }
}

/// `[inputs]`: the files and stops of the calibration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InputsSection {
    /// The POS's identity (Group 99 system version), when the recording gave it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pos_identity: Option<String>,
    /// `[[inputs.files]]`: every file read (empty when the writer did not record them).
    pub files: Vec<InputFile>,
    /// `[[inputs.stops]]`: one row per stop.
    pub stops: Vec<StopInput>,
}

impl InputsSection {
    /// Whether nothing is recorded (the section is then left out of the file).
    pub fn is_empty(&self) -> bool {
        self.pos_identity.is_none() && self.files.is_empty() && self.stops.is_empty()
    }
}

/// One input file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputFile {
    /// What it is: `scene 0`, `pos`, `targets`, `site`...
    pub role: String,
    /// The path as given.
    pub path: String,
    /// Size (bytes).
    pub bytes: u64,
    /// SHA-256 of the whole file, lowercase hex.
    pub sha256: String,
}

/// One stop: its time window and what the scanner said about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopInput {
    /// Stop index (0-based).
    pub stop: u32,
    /// GPS time of the scene's first echo (ns since the GPS epoch).
    pub start_gps_ns: i64,
    /// GPS time of the scene's last echo (ns since the GPS epoch).
    pub end_gps_ns: i64,
    /// POS navigation records averaged over the window.
    pub nav_records: u32,
    /// Echoes seen in the scene.
    pub echoes_seen: u64,
    /// Echoes above the threshold, given to the extraction.
    pub echoes_kept: u64,
    /// Rejected clusters below [`LISTED_CLUSTER_MIN_POINTS`] points (speckle), not listed.
    pub small_clusters: u32,
    /// The scanner's identity from the stream's `header` packet (type, serial, build).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scanner: Option<String>,
}

/// `[[rejected_clusters]]`: a cluster of echoes above the threshold that is not a target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RejectedClusterRow {
    /// Stop index (0-based).
    pub stop: u32,
    /// Mean of the cluster's points in the scanner frame `l` (m).
    pub centroid_l_m: [f64; 3],
    /// Points in the cluster.
    pub points: u32,
    /// The test it failed: `min_points`, `max_points`, `fit`, `flatness`, `radius`,
    /// `elongation` or `roundness`.
    pub test: String,
    /// The failed test with its numbers.
    pub reason: String,
}

/// The short name of the test a cluster failed.
pub fn test_name(reason: &RejectReason) -> &'static str {
    match reason {
        RejectReason::TooFewPoints { .. } => "min_points",
        RejectReason::TooManyPoints { .. } => "max_points",
        RejectReason::Degenerate => "fit",
        RejectReason::NotFlat { .. } => "flatness",
        RejectReason::WrongRadius { .. } => "radius",
        RejectReason::Elongated { .. } => "elongation",
        RejectReason::NotRound { .. } => "roundness",
    }
}

impl RejectedClusterRow {
    /// The row of one rejected cluster of stop `stop`.
    pub fn new(stop: usize, c: &RejectedCluster) -> Self {
        Self {
            stop: stop as u32,
            centroid_l_m: c.centroid_l_m.into(),
            points: c.points as u32,
            test: test_name(&c.reason).into(),
            reason: c.reason.to_string(),
        }
    }
}

/// Bytes of a scene's start searched for its `header` packet (it is the first packet).
pub(crate) const HEADER_SEARCH_BYTES: usize = 1 << 20;

/// Lowercase hex of a digest.
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Size, SHA-256 and first bytes (up to [`HEADER_SEARCH_BYTES`]) of a stream, taken as its
/// bytes pass ([`StreamHasher`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamDigest {
    /// Bytes seen.
    pub bytes: u64,
    /// SHA-256 of them, lowercase hex.
    pub sha256: String,
    /// The first of them, where an RXP stream's `header` packet is ([`rxp_identity`]).
    pub head: Vec<u8>,
}

/// Hashes a stream piece by piece (the calibration file names its inputs by their hash): a
/// recording as it is written, a scene as it is read, so the bytes are hashed once, as they
/// pass, and are the bytes that were used.
#[derive(Clone, Default)]
pub struct StreamHasher {
    hasher: Sha256,
    bytes: u64,
    head: Vec<u8>,
}

impl std::fmt::Debug for StreamHasher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamHasher")
            .field("bytes", &self.bytes)
            .finish_non_exhaustive()
    }
}

impl StreamHasher {
    /// Before the first byte.
    pub fn new() -> Self {
        Self::default()
    }

    /// The next bytes of the stream.
    pub fn update(&mut self, bytes: &[u8]) {
        self.hasher.update(bytes);
        self.bytes += bytes.len() as u64;
        let room = HEADER_SEARCH_BYTES.saturating_sub(self.head.len());
        self.head.extend_from_slice(&bytes[..bytes.len().min(room)]);
    }

    /// Bytes so far.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// The digest of everything given.
    pub fn finish(self) -> StreamDigest {
        StreamDigest {
            bytes: self.bytes,
            sha256: hex(&self.hasher.finalize()),
            head: self.head,
        }
    }
}

/// The [`StreamDigest`] of a file.
fn digest(path: &Path) -> io::Result<StreamDigest> {
    let mut file = crate::regular_file::open(path)?;
    let mut hasher = StreamHasher::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => hasher.update(&buf[..n]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        }
    }
    Ok(hasher.finish())
}

impl InputFile {
    /// Reads the file to record its size and SHA-256.
    pub fn read(role: &str, path: &Path) -> io::Result<Self> {
        Ok(Self::read_with_head(role, path)?.0)
    }

    /// A row for bytes held in memory (`path` names where they came from).
    pub fn of_bytes(role: &str, path: &str, bytes: &[u8]) -> Self {
        Self {
            role: role.to_owned(),
            path: path.to_owned(),
            bytes: bytes.len() as u64,
            sha256: hex(&Sha256::digest(bytes)),
        }
    }

    /// [`InputFile::read`], also returning the file's first bytes.
    pub fn read_with_head(role: &str, path: &Path) -> io::Result<(Self, Vec<u8>)> {
        let d = digest(path)?;
        Ok((Self::of_digest(role, path, &d), d.head))
    }

    /// A row for a file whose bytes were hashed as they were read (`digest`).
    pub fn of_digest(role: &str, path: &Path, digest: &StreamDigest) -> Self {
        Self {
            role: role.to_owned(),
            path: path.display().to_string(),
            bytes: digest.bytes,
            sha256: digest.sha256.clone(),
        }
    }
}

/// The scanner's identity from the first `header` packet in the start of an RXP stream:
/// `"<type> serial <serial> build <build>"` (empty parts left out); `None` when there is none.
pub fn rxp_identity(head: &[u8]) -> Option<String> {
    let mut framer = RxpFramer::new();
    let mut pos = 0;
    // The header leads the stream; a few packets in without one, there is none.
    for _ in 0..256 {
        let packet = match framer.decode_slice_eof(head, &mut pos) {
            Ok(Some(p)) => p,
            Ok(None) => return None,
            Err(_) => continue,
        };
        if packet.id != PacketId::HEADER {
            continue;
        }
        let Ok(Packet::Header(h)) =
            Packet::decode(packet.id, &Bytes::copy_from_slice(packet.payload))
        else {
            return None;
        };
        let clean = |s: &str| {
            s.trim_matches(|c: char| c == '\0' || c.is_whitespace())
                .to_owned()
        };
        let mut parts = Vec::new();
        let (t, serial, build) = (clean(&h.type_id), clean(&h.serial), clean(&h.build));
        if !t.is_empty() {
            parts.push(t);
        }
        if !serial.is_empty() {
            parts.push(format!("serial {serial}"));
        }
        if !build.is_empty() {
            parts.push(format!("build {build}"));
        }
        return (!parts.is_empty()).then(|| parts.join(" "));
    }
    None
}
