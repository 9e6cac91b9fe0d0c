//! NMEA + PPS time model: a pure state machine that dates PPS edges with the UTC second the
//! ZDA / RMC / GGA sentences name, and measures the host clock's offset from GNSS time.
//!
//! # Inputs
//!
//! - [`TimeModel::on_pps_edge`]: the host-clock time of a PPS edge (ns, whatever host clock
//!   the caller uses, e.g. `CLOCK_REALTIME` read by the PPS driver);
//! - [`TimeModel::on_sentence`]: a parsed [`TimeSentence`] with the host time its line was
//!   received;
//! - [`TimeModel::on_dated_edge`]: an edge with its UTC already attached (gpsd's `PPS`
//!   report), the same as an edge plus a dated sentence received at it;
//! - [`TimeModel::status`] / [`TimeModel::advance`]: the caller's "now" on the same clock.
//!
//! The model never reads a clock. Events may be delivered in any order (the PPS and serial
//! readers are separate tasks): pairing uses the host times, not the call order, and an edge
//! is settled only once the host time has passed its pairing interval by
//! [`TimeModelConfig::reorder_slack_ns`].
//!
//! # Pairing rule
//!
//! With [`SentenceTiming::AfterEdge`] (the default; u-blox, Septentrio, Trimble and most
//! receivers), the edge at host time `e` marks the start of the UTC second named by the
//! sentences received in `[e, min(e + W, next edge))`, `W` =
//! [`TimeModelConfig::pairing_window_ns`] (1 s by default). With
//! [`SentenceTiming::BeforeEdge`] (receivers that announce the coming edge), the sentences in
//! `[max(e - W, previous edge), e]` name edge `e`. Only sentences whose time field is on a
//! whole second (fraction below [`TimeModelConfig::max_fraction_ns`]) label an edge, and, by
//! default, only sentences that claim a valid fix (RMC status `A`/`D`, GGA quality 1-5;
//! ZDA always). Sentences that no edge claims are counted as orphans.
//!
//! # Checks
//!
//! Each settled edge is checked before it counts toward the lock:
//!
//! - the interval from the last good edge is a whole number of seconds within
//!   [`TimeModelConfig::edge_interval_tolerance_ns`] (a false or extra edge fails);
//! - the named second advanced by that same number of seconds since the previously labelled
//!   edge (date included when both have one; across midnight for GGA's time of day);
//! - all sentences of one edge agree;
//! - the offset (UTC minus host) agrees with the trend of the recent window within
//!   [`TimeModelConfig::offset_jump_tolerance_ns`].
//!
//! After a failure the model reports [`TimeStatus::Inconsistent`] with the numbers until
//! [`TimeModelConfig::min_consistent_edges`] consecutive edges pass, and the offset window
//! restarts. The output is UTC; the caller adds leap seconds for GPS time
//! (GPS = UTC + leap, e.g. 18 s since 2017).

use std::collections::VecDeque;

use crate::date::SECONDS_PER_DAY;
use crate::sentence::TimeSentence;
use crate::time_status::{
    EdgeFix, Inconsistency, Lock, OffsetStats, TimeModelStats, TimeStatus, UtcSecond,
};

const NS_PER_S: i64 = 1_000_000_000;

/// Which edge a sentence names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SentenceTiming {
    /// The sentence follows the edge whose second it names (usual).
    #[default]
    AfterEdge,
    /// The sentence precedes the edge whose second it names.
    BeforeEdge,
}

/// Tuning of the time model. All durations in nanoseconds of the host clock.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeModelConfig {
    /// Which edge a sentence names.
    pub sentence_timing: SentenceTiming,
    /// Longest delay between an edge and a sentence naming it (default 1 s).
    pub pairing_window_ns: i64,
    /// How late an event may be delivered relative to others (default 200 ms); edges settle
    /// this long after their pairing interval closes.
    pub reorder_slack_ns: i64,
    /// Largest fractional second a labelling sentence may carry (default 10 ms).
    pub max_fraction_ns: u64,
    /// Largest distance of an edge interval from a whole number of seconds (default 10 ms).
    pub edge_interval_tolerance_ns: i64,
    /// Largest offset change from the recent trend (default 10 ms).
    pub offset_jump_tolerance_ns: i64,
    /// No edge for this long means [`TimeStatus::NoPps`] (default 1.5 s).
    pub pps_timeout_ns: i64,
    /// Consecutive consistent edges needed for a lock (default 3, at least 1).
    pub min_consistent_edges: u32,
    /// Edges in the offset statistics window (default 32, at least 1).
    pub stats_window: usize,
    /// Ignore RMC with status `V` and GGA with quality 0 or 6-8 (default true).
    pub require_valid_fix: bool,
}

impl Default for TimeModelConfig {
    fn default() -> Self {
        Self {
            sentence_timing: SentenceTiming::AfterEdge,
            pairing_window_ns: NS_PER_S,
            reorder_slack_ns: 200_000_000,
            max_fraction_ns: 10_000_000,
            edge_interval_tolerance_ns: 10_000_000,
            offset_jump_tolerance_ns: 10_000_000,
            pps_timeout_ns: 1_500_000_000,
            min_consistent_edges: 3,
            stats_window: 32,
            require_valid_fix: true,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Label {
    rx_ns: i64,
    /// Preference as a date source: a dated edge (gpsd's PPS) 3, else the sentence's rank.
    date_rank: u8,
    utc: UtcSecond,
}

/// The NMEA + PPS time model. See the module documentation.
#[derive(Debug, Clone)]
pub struct TimeModel {
    cfg: TimeModelConfig,
    /// Edges not yet settled, sorted by host time.
    edges: VecDeque<i64>,
    /// Labelling sentences not yet claimed, sorted by receive time.
    labels: VecDeque<Label>,
    /// Latest host time seen in any event or `now`.
    watermark: Option<i64>,
    last_edge_seen: Option<i64>,
    last_settled_edge: Option<i64>,
    last_good_edge: Option<i64>,
    previous_edge_failed: bool,
    last_labelled: Option<(i64, UtcSecond)>,
    unlabelled_run: u32,
    consistent_run: u32,
    last_inconsistency: Option<Inconsistency>,
    window: VecDeque<(i64, i64)>,
    fixes: VecDeque<EdgeFix>,
    stats: TimeModelStats,
}

/// Most unsettled edges and sentences kept; older ones are dropped (counted).
const MAX_PENDING: usize = 64;
/// Most settled fixes kept for [`TimeModel::pop_fix`].
const MAX_FIXES: usize = 256;

impl TimeModel {
    /// A model with the given configuration.
    pub fn new(mut cfg: TimeModelConfig) -> Self {
        cfg.min_consistent_edges = cfg.min_consistent_edges.max(1);
        cfg.stats_window = cfg.stats_window.max(1);
        Self {
            cfg,
            edges: VecDeque::new(),
            labels: VecDeque::new(),
            watermark: None,
            last_edge_seen: None,
            last_settled_edge: None,
            last_good_edge: None,
            previous_edge_failed: false,
            last_labelled: None,
            unlabelled_run: 0,
            consistent_run: 0,
            last_inconsistency: None,
            window: VecDeque::new(),
            fixes: VecDeque::new(),
            stats: TimeModelStats::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &TimeModelConfig {
        &self.cfg
    }

    /// Counters so far.
    pub fn stats(&self) -> TimeModelStats {
        self.stats
    }

    /// A PPS edge at host time `edge_host_ns`.
    pub fn on_pps_edge(&mut self, edge_host_ns: i64) {
        self.stats.edges += 1;
        self.last_edge_seen = Some(
            self.last_edge_seen
                .map_or(edge_host_ns, |l| l.max(edge_host_ns)),
        );
        if self.last_settled_edge.is_some_and(|s| edge_host_ns <= s) {
            self.stats.late_edges += 1;
        } else {
            let at = self.edges.partition_point(|&e| e <= edge_host_ns);
            self.edges.insert(at, edge_host_ns);
            if self.edges.len() > MAX_PENDING {
                self.edges.pop_front();
                self.stats.late_edges += 1;
            }
        }
        self.advance(edge_host_ns);
    }

    /// A time sentence whose line was received at host time `rx_host_ns`.
    pub fn on_sentence(&mut self, sentence: &TimeSentence, rx_host_ns: i64) {
        match self.label_of(sentence, rx_host_ns) {
            Some(label) => {
                let at = self.labels.partition_point(|l| l.rx_ns <= rx_host_ns);
                self.labels.insert(at, label);
                if self.labels.len() > MAX_PENDING {
                    self.labels.pop_front();
                    self.stats.orphan_sentences += 1;
                }
            }
            None => self.stats.ignored_sentences += 1,
        }
        self.advance(rx_host_ns);
    }

    /// A PPS edge that arrives with the UTC second it starts, as gpsd's `PPS` report gives
    /// it: `edge_host_ns` on the host clock and `utc_unix_ns` (Unix ns, UTC) of the same
    /// instant. A fraction of a second in `utc_unix_ns` moves the edge on the host clock by
    /// the same amount, so the offset (UTC minus host) is kept exactly. The edge then goes
    /// through the same pairing and checks as [`on_pps_edge`](Self::on_pps_edge) with a
    /// sentence received at the edge (a dated one, preferred over any sentence's date).
    pub fn on_dated_edge(&mut self, edge_host_ns: i64, utc_unix_ns: i64) {
        let unix_s = utc_unix_ns.div_euclid(NS_PER_S);
        let edge = edge_host_ns.saturating_sub(utc_unix_ns.rem_euclid(NS_PER_S));
        let days = unix_s.div_euclid(SECONDS_PER_DAY);
        let second_of_day = u32::try_from(unix_s.rem_euclid(SECONDS_PER_DAY)).unwrap_or(0);
        let Some(date) = crate::date::Date::from_days_since_unix_epoch(days) else {
            self.stats.ignored_sentences += 1;
            self.on_pps_edge(edge);
            return;
        };
        let label = Label {
            rx_ns: edge,
            date_rank: 3,
            utc: UtcSecond {
                date: Some(date),
                second_of_day,
            },
        };
        let at = self.labels.partition_point(|l| l.rx_ns <= edge);
        self.labels.insert(at, label);
        if self.labels.len() > MAX_PENDING {
            self.labels.pop_front();
            self.stats.orphan_sentences += 1;
        }
        self.on_pps_edge(edge);
    }

    /// Lets host time pass: settles every edge whose pairing interval closed before
    /// `now_host_ns - reorder_slack_ns`.
    pub fn advance(&mut self, now_host_ns: i64) {
        let watermark = self.watermark.map_or(now_host_ns, |w| w.max(now_host_ns));
        self.watermark = Some(watermark);
        let slack = self.cfg.reorder_slack_ns;
        let w = self.cfg.pairing_window_ns;
        while let Some(&edge) = self.edges.front() {
            let (lo, hi) = match self.cfg.sentence_timing {
                SentenceTiming::AfterEdge => {
                    let next = self.edges.get(1).copied().unwrap_or(i64::MAX);
                    (edge, edge.saturating_add(w).min(next))
                }
                SentenceTiming::BeforeEdge => {
                    let previous = self.last_settled_edge.unwrap_or(i64::MIN);
                    (edge.saturating_sub(w).max(previous), edge.saturating_add(1))
                }
            };
            if watermark < hi.saturating_add(slack) {
                break;
            }
            self.edges.pop_front();
            let mut claimed = Vec::new();
            while let Some(label) = self.labels.front().copied() {
                if label.rx_ns >= hi {
                    break;
                }
                self.labels.pop_front();
                if label.rx_ns < lo {
                    self.stats.orphan_sentences += 1;
                } else {
                    claimed.push(label);
                }
            }
            self.settle(edge, &claimed);
            self.last_settled_edge = Some(edge);
        }
        // Sentences that no edge, even a late one, can claim any more.
        let horizon = watermark.saturating_sub(w.saturating_add(slack.saturating_mul(2)));
        while self.labels.front().is_some_and(|l| l.rx_ns < horizon) {
            self.labels.pop_front();
            self.stats.orphan_sentences += 1;
        }
    }

    /// The next settled labelled edge, oldest first.
    pub fn pop_fix(&mut self) -> Option<EdgeFix> {
        self.fixes.pop_front()
    }

    /// Settles what `now_host_ns` allows, then reports the state.
    pub fn status(&mut self, now_host_ns: i64) -> TimeStatus {
        self.advance(now_host_ns);
        let fresh = self
            .last_edge_seen
            .is_some_and(|e| now_host_ns.saturating_sub(e) <= self.cfg.pps_timeout_ns);
        if !fresh {
            return TimeStatus::NoPps {
                last_edge_host_ns: self.last_edge_seen,
            };
        }
        if self.unlabelled_run > 0 {
            return TimeStatus::NoTimeSentence {
                unlabelled_edges: self.unlabelled_run,
            };
        }
        if let Some(reason) = self.last_inconsistency {
            return TimeStatus::Inconsistent {
                reason,
                consistent_edges: self.consistent_run,
            };
        }
        let needed = self.cfg.min_consistent_edges;
        let (edge_host_ns, utc) = match self.last_labelled {
            Some(l) if self.consistent_run >= needed => l,
            _ => {
                return TimeStatus::Acquiring {
                    consistent_edges: self.consistent_run,
                    needed,
                }
            }
        };
        match (utc.unix_seconds(), self.offset_stats()) {
            (Some(unix_seconds), Some(offset)) => TimeStatus::Locked(Lock {
                edge_host_ns,
                utc,
                unix_seconds,
                offset,
            }),
            _ => TimeStatus::NoDate {
                second_of_day: utc.second_of_day,
            },
        }
    }

    /// Offset statistics over the current window, or `None` when it is empty.
    pub fn offset_stats(&self) -> Option<OffsetStats> {
        let &(t0, o0) = self.window.front()?;
        let &(_, last) = self.window.back()?;
        let fit = fit_line(&self.window, t0, o0);
        Some(OffsetStats {
            samples: self.window.len(),
            offset_ns: last,
            drift_ppb: fit.slope * 1e9,
            jitter_rms_ns: fit.rms,
            jitter_max_abs_ns: fit.max_abs,
        })
    }

    /// GNSS UTC (Unix ns, no leap seconds) at host time `host_ns`, from the window's fitted
    /// offset line; `None` without samples. Meaningful only while [`TimeStatus::Locked`].
    pub fn utc_unix_ns_at(&self, host_ns: i64) -> Option<i64> {
        Some(host_ns.saturating_add(self.window_prediction(host_ns)?))
    }

    fn label_of(&self, s: &TimeSentence, rx_ns: i64) -> Option<Label> {
        let tod = s.time_of_day_ns?;
        let fraction = tod % NS_PER_S as u64;
        if fraction > self.cfg.max_fraction_ns {
            return None;
        }
        if self.cfg.require_valid_fix && !s.claims_valid_fix() {
            return None;
        }
        let second_of_day = u32::try_from(tod / NS_PER_S as u64).ok()?;
        Some(Label {
            rx_ns,
            date_rank: s.kind.date_rank(),
            utc: UtcSecond {
                date: s.date,
                second_of_day,
            },
        })
    }

    /// Checks one settled edge and records the outcome.
    fn settle(&mut self, edge: i64, claimed: &[Label]) {
        let mut problem = self.check_interval(edge);
        if claimed.is_empty() {
            self.stats.unlabelled_edges += 1;
            self.unlabelled_run = self.unlabelled_run.saturating_add(1);
            if let Some(p) = problem {
                self.fail(p);
            }
            return;
        }
        self.stats.labelled_edges += 1;
        self.unlabelled_run = 0;
        let utc = match merge(claimed) {
            Ok(Some(utc)) => utc,
            Ok(None) => return,
            Err(p) => {
                self.fail(problem.unwrap_or(p));
                return;
            }
        };
        if let Some((previous_edge, previous)) = self.last_labelled {
            problem = problem.or_else(|| second_step(previous_edge, previous, edge, utc));
        }
        let offset_ns = utc
            .unix_seconds()
            .map(|u| u.saturating_mul(NS_PER_S).saturating_sub(edge));
        if let (None, Some(offset)) = (problem, offset_ns) {
            problem = self.check_offset(edge, offset);
        }
        self.last_labelled = Some((edge, utc));
        self.push_fix(EdgeFix {
            edge_host_ns: edge,
            utc,
            offset_ns,
            consistent: problem.is_none(),
        });
        match problem {
            Some(p) => self.fail(p),
            None => {
                self.consistent_run = self.consistent_run.saturating_add(1);
                if self.consistent_run >= self.cfg.min_consistent_edges {
                    self.last_inconsistency = None;
                }
                if let Some(offset) = offset_ns {
                    self.window.push_back((edge, offset));
                    if self.window.len() > self.cfg.stats_window {
                        self.window.pop_front();
                    }
                }
            }
        }
    }

    fn fail(&mut self, reason: Inconsistency) {
        self.stats.inconsistencies += 1;
        self.consistent_run = 0;
        self.last_inconsistency = Some(reason);
        self.window.clear();
    }

    fn push_fix(&mut self, fix: EdgeFix) {
        self.fixes.push_back(fix);
        if self.fixes.len() > MAX_FIXES {
            self.fixes.pop_front();
        }
    }

    /// Interval check against the last good edge. Two consecutive edges consistent with each
    /// other but not with the last good one (a host clock step) start a new timeline.
    fn check_interval(&mut self, edge: i64) -> Option<Inconsistency> {
        let tol = self.cfg.edge_interval_tolerance_ns;
        let Some(good) = self.last_good_edge else {
            self.last_good_edge = Some(edge);
            self.previous_edge_failed = false;
            return None;
        };
        let result = interval_deviation(edge.saturating_sub(good), tol);
        let previous = self.last_settled_edge;
        let outcome = match result {
            Ok(()) => None,
            Err(p) => {
                let rejoin = self.previous_edge_failed
                    && previous
                        .is_some_and(|p| interval_deviation(edge.saturating_sub(p), tol).is_ok());
                if rejoin {
                    None
                } else {
                    Some(p)
                }
            }
        };
        if outcome.is_none() {
            self.last_good_edge = Some(edge);
        }
        self.previous_edge_failed = outcome.is_some();
        outcome
    }

    fn check_offset(&self, edge: i64, offset: i64) -> Option<Inconsistency> {
        let predicted = self.window_prediction(edge)?;
        let jump = offset.saturating_sub(predicted);
        (jump.saturating_abs() > self.cfg.offset_jump_tolerance_ns).then_some(
            Inconsistency::OffsetJump {
                jump_ns: jump,
                tolerance_ns: self.cfg.offset_jump_tolerance_ns,
            },
        )
    }

    /// Offset predicted at host time `t` by the window's line, ns.
    fn window_prediction(&self, t: i64) -> Option<i64> {
        let &(t0, o0) = self.window.front()?;
        let fit = fit_line(&self.window, t0, o0);
        let rel = fit.intercept + fit.slope * t.saturating_sub(t0) as f64;
        Some(o0.saturating_add(rel.round() as i64))
    }
}

/// `Err` when `interval_ns` is not within `tol` of a positive whole number of seconds.
fn interval_deviation(interval_ns: i64, tol: i64) -> Result<(), Inconsistency> {
    let whole = (interval_ns.saturating_add(NS_PER_S / 2))
        .div_euclid(NS_PER_S)
        .max(1);
    let deviation = interval_ns.saturating_sub(whole.saturating_mul(NS_PER_S));
    if deviation.saturating_abs() > tol {
        Err(Inconsistency::EdgeInterval {
            interval_ns,
            deviation_ns: deviation,
            tolerance_ns: tol,
        })
    } else {
        Ok(())
    }
}

fn second_step(
    previous_edge: i64,
    previous: UtcSecond,
    edge: i64,
    utc: UtcSecond,
) -> Option<Inconsistency> {
    let edge_step_s = (edge
        .saturating_sub(previous_edge)
        .saturating_add(NS_PER_S / 2))
    .div_euclid(NS_PER_S);
    let label_step_s = match (previous.unix_seconds(), utc.unix_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => (i64::from(utc.second_of_day) - i64::from(previous.second_of_day))
            .rem_euclid(SECONDS_PER_DAY),
    };
    let expected = if previous.date.is_some() && utc.date.is_some() {
        edge_step_s
    } else {
        edge_step_s.rem_euclid(SECONDS_PER_DAY)
    };
    (label_step_s != expected).then_some(Inconsistency::SecondStep {
        edge_step_s,
        label_step_s,
    })
}

/// One UTC second from all sentences claimed by an edge (`None` when there are none); the
/// date comes from the best source (ZDA over RMC over GGA).
fn merge(claimed: &[Label]) -> Result<Option<UtcSecond>, Inconsistency> {
    let Some(first) = claimed.first() else {
        return Ok(None);
    };
    let first_dated = claimed.iter().find(|l| l.utc.date.is_some());
    for label in claimed {
        let reference = match (label.utc.date, first_dated) {
            (Some(_), Some(dated)) => dated.utc,
            _ => first.utc,
        };
        let clash = label.utc.second_of_day != reference.second_of_day
            || matches!((label.utc.date, reference.date), (Some(a), Some(b)) if a != b);
        if clash {
            return Err(Inconsistency::SentencesDisagree {
                first: reference,
                second: label.utc,
            });
        }
    }
    let date = claimed
        .iter()
        .filter(|l| l.utc.date.is_some())
        .max_by_key(|l| l.date_rank)
        .and_then(|l| l.utc.date);
    Ok(Some(UtcSecond {
        date,
        second_of_day: first.utc.second_of_day,
    }))
}

struct Fit {
    intercept: f64,
    slope: f64,
    rms: f64,
    max_abs: f64,
}

/// Least-squares line through `(host - t0, offset - o0)`, in ns.
fn fit_line(window: &VecDeque<(i64, i64)>, t0: i64, o0: i64) -> Fit {
    let n = window.len() as f64;
    let points = || {
        window
            .iter()
            .map(move |&(t, o)| (t.saturating_sub(t0) as f64, o.saturating_sub(o0) as f64))
    };
    let (mean_t, mean_o) = points().fold((0.0, 0.0), |(st, so), (t, o)| (st + t / n, so + o / n));
    let (sxx, sxy) = points().fold((0.0, 0.0), |(sxx, sxy), (t, o)| {
        (
            sxx + (t - mean_t) * (t - mean_t),
            sxy + (t - mean_t) * (o - mean_o),
        )
    });
    let slope = if window.len() >= 2 && sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    };
    let intercept = mean_o - slope * mean_t;
    let (sum_sq, max_abs) = points().fold((0.0f64, 0.0f64), |(ss, m), (t, o)| {
        let r = o - (intercept + slope * t);
        (ss + r * r, m.max(r.abs()))
    });
    let rms = if window.len() >= 3 {
        (sum_sq / (n - 2.0)).sqrt()
    } else {
        0.0
    };
    Fit {
        intercept,
        slope,
        rms,
        max_abs,
    }
}
