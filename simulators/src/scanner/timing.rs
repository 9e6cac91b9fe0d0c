//! How long a VZ-400 takes to scan a window: the mirror, the head and the measurement rate.
//!
//! The limits are the datasheet figures of `shared/reference/riegl-vz400-rxp.md` §5 (line scan
//! 3-120 lines/s, head 0-60 deg/s, steps 0.0024-0.288 deg vertical and 0.0024-0.5 deg
//! horizontal, 122 kHz effective in the high-speed program), taken from the scenario.
//!
//! The mirror model is **INFERRED** (no RIEGL document describes it): the rotating polygon
//! sweeps the whole line field (theta `line_field_deg`, by default the full vertical field
//! 30..130 deg) on every line, whatever the window; the window only selects which of the
//! shots are fired and kept. With `n = (field_max - field_min) / theta_step` (a real number)
//! shot positions per sweep:
//!
//! ```text
//! line_s = max(n / measurement_rate_hz, 1 / line_rate_max_hz, phi_step / head_rate_max_deg_s)
//! ```
//!
//! and a step whose free line (`n / measurement_rate_hz`) would be longer than
//! `1 / line_rate_min_hz` is refused (at 122 kHz over 100 deg that is any step finer than
//! 0.00246 deg: the datasheet's minimum step). Inside a line the shot at zenith angle theta is
//! fired `(theta - field_min) / (field_max - field_min) * line_s` after the line's start.
//!
//! A frame scan first turns the head from where it is to the window's `phi_min` at
//! `head_rate_max_deg_s`, the shorter way round (no shots), then scans `lines` lines of
//! `line_s` each, line `j` at `phi_min + j * phi_step`, and leaves the head on the last line's
//! angle: `duration = slew_s + lines * line_s`.

use crate::scenario::{FieldOfView, Scanner};

/// Relative tolerance of the step and field comparisons (decimal steps sent as text).
const REL_TOL: f64 = 1e-9;

/// The scanner's mechanical and rate limits (from the scenario's `[scanner]` table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanMechanics {
    /// Effective measurement rate, shots/s.
    pub measurement_rate_hz: f64,
    /// Slowest mirror line rate, lines/s.
    pub line_rate_min_hz: f64,
    /// Fastest mirror line rate, lines/s.
    pub line_rate_max_hz: f64,
    /// Fastest head (frame axis) rotation, deg/s.
    pub head_rate_max_deg_s: f64,
    /// Zenith angles the mirror sweeps on every line, (first, last), deg.
    pub line_field_deg: [f64; 2],
    /// Finest and coarsest zenith step, deg.
    pub theta_step_deg: [f64; 2],
    /// Finest and coarsest head step between lines, deg.
    pub phi_step_deg: [f64; 2],
}

/// Which limit sets the length of a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineLimit {
    /// The shots of the swept field at the measurement rate.
    Shots,
    /// The mirror's fastest line rate.
    LineRate,
    /// The head's fastest rotation over one head step.
    HeadRate,
}

/// The predicted timing of one scan pattern.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowTiming {
    /// Head rotation before the first line, s.
    pub slew_s: f64,
    /// Length of one line (one mirror sweep), s.
    pub line_s: f64,
    /// What set `line_s`.
    pub limit: LineLimit,
    /// Lines of the frame.
    pub lines: u32,
    /// Shots kept per line (the window's zenith angles).
    pub shots_per_line: u32,
}

impl WindowTiming {
    /// The lines alone, s.
    pub fn lines_s(&self) -> f64 {
        f64::from(self.lines) * self.line_s
    }

    /// From the command to the end of the last line: slew plus lines, s.
    pub fn duration_s(&self) -> f64 {
        self.slew_s + self.lines_s()
    }

    /// Shots of the whole frame.
    pub fn shots(&self) -> u64 {
        u64::from(self.lines) * u64::from(self.shots_per_line)
    }
}

/// The axis a step belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The zenith (line) angle.
    Theta,
    /// The head (frame) angle.
    Phi,
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Axis::Theta => "theta",
            Axis::Phi => "phi",
        })
    }
}

/// Why the scanner refuses a scan pattern.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WindowError {
    /// A value is not a finite number.
    #[error("the field of view has a value that is not a finite number")]
    NotFinite,
    /// A step is not positive.
    #[error("the {axis} step {step_deg} deg is not positive")]
    StepNotPositive {
        /// Axis.
        axis: Axis,
        /// Step, deg.
        step_deg: f64,
    },
    /// A step is finer than the scanner's finest.
    #[error("the {axis} step {step_deg} deg is finer than the scanner's minimum of {min_deg} deg")]
    StepTooFine {
        /// Axis.
        axis: Axis,
        /// Step, deg.
        step_deg: f64,
        /// The finest step, deg.
        min_deg: f64,
    },
    /// A step is coarser than the scanner's coarsest.
    #[error(
        "the {axis} step {step_deg} deg is coarser than the scanner's maximum of {max_deg} deg"
    )]
    StepTooCoarse {
        /// Axis.
        axis: Axis,
        /// Step, deg.
        step_deg: f64,
        /// The coarsest step, deg.
        max_deg: f64,
    },
    /// The theta step needs a line slower than the mirror's slowest.
    #[error(
        "the theta step {step_deg} deg needs a line of {line_s:.4} s, slower than the mirror's \
         slowest of {min_hz} lines/s"
    )]
    LineTooSlow {
        /// Step, deg.
        step_deg: f64,
        /// The line it would need, s.
        line_s: f64,
        /// The slowest line rate, lines/s.
        min_hz: f64,
    },
    /// The zenith range is reversed or outside the line field.
    #[error(
        "theta {theta_min_deg}..{theta_max_deg} deg is not an increasing range inside the line \
         field {field_min_deg}..{field_max_deg} deg"
    )]
    ThetaRange {
        /// First zenith angle, deg.
        theta_min_deg: f64,
        /// Last zenith angle, deg.
        theta_max_deg: f64,
        /// Line field start, deg.
        field_min_deg: f64,
        /// Line field end, deg.
        field_max_deg: f64,
    },
    /// The head range is not `phi_min` in [0, 360) and `phi_max` in `phi_min..=phi_min + 360`.
    #[error(
        "phi {phi_min_deg}..{phi_max_deg} deg is not a range starting in [0, 360) deg and at \
         most one revolution long"
    )]
    PhiRange {
        /// First head angle, deg.
        phi_min_deg: f64,
        /// Last head angle, deg.
        phi_max_deg: f64,
    },
}

impl ScanMechanics {
    /// The limits of a scenario's scanner.
    pub fn from_scanner(s: &Scanner) -> Self {
        ScanMechanics {
            measurement_rate_hz: s.measurement_rate_hz,
            line_rate_min_hz: s.line_rate_min_hz,
            line_rate_max_hz: s.line_rate_max_hz,
            head_rate_max_deg_s: s.head_rate_max_deg_s,
            line_field_deg: s.line_field_deg,
            theta_step_deg: [s.theta_step_min_deg, s.theta_step_max_deg],
            phi_step_deg: [s.phi_step_min_deg, s.phi_step_max_deg],
        }
    }

    /// Width of the line field, deg.
    pub fn line_field_span_deg(&self) -> f64 {
        self.line_field_deg[1] - self.line_field_deg[0]
    }

    /// The line the measurement rate alone would give at `theta_step_deg`, s.
    pub fn free_line_s(&self, theta_step_deg: f64) -> f64 {
        self.line_field_span_deg() / theta_step_deg / self.measurement_rate_hz
    }

    /// The length of one line and what sets it, for a zenith step and a head step (0 for 2D
    /// line scanning at a fixed head angle), s.
    pub fn line_s(&self, theta_step_deg: f64, phi_step_deg: f64) -> (f64, LineLimit) {
        let shots = self.free_line_s(theta_step_deg);
        let mirror = 1.0 / self.line_rate_max_hz;
        let head = phi_step_deg.max(0.0) / self.head_rate_max_deg_s;
        if shots >= mirror && shots >= head {
            (shots, LineLimit::Shots)
        } else if mirror >= head {
            (mirror, LineLimit::LineRate)
        } else {
            (head, LineLimit::HeadRate)
        }
    }

    /// Time after a line's start at which the shot at zenith angle `theta_deg` is fired, s
    /// (clamped to the line for an angle outside the field).
    pub fn shot_offset_s(&self, theta_deg: f64, line_s: f64) -> f64 {
        let f = (theta_deg - self.line_field_deg[0]) / self.line_field_span_deg();
        f.clamp(0.0, 1.0) * line_s
    }

    /// Time of shot `i` (zenith angle `theta_min + i * theta_step`) of line `j` of a frame
    /// scan of `fov` with `timing`, s after the command.
    pub fn shot_time_s(&self, timing: &WindowTiming, fov: &FieldOfView, j: u32, i: u32) -> f64 {
        let theta = fov.theta_min_deg + f64::from(i) * fov.theta_step_deg;
        timing.slew_s + f64::from(j) * timing.line_s + self.shot_offset_s(theta, timing.line_s)
    }

    /// The head's rotation from `from_deg` to `to_deg` the shorter way round, deg (signed,
    /// in [-180, 180]).
    pub fn slew_delta_deg(from_deg: f64, to_deg: f64) -> f64 {
        let d = (to_deg - from_deg).rem_euclid(360.0);
        if d > 180.0 {
            d - 360.0
        } else {
            d
        }
    }

    /// Time the head takes from `from_deg` to `to_deg`, the shorter way round, s.
    pub fn slew_s(&self, from_deg: f64, to_deg: f64) -> f64 {
        Self::slew_delta_deg(from_deg, to_deg).abs() / self.head_rate_max_deg_s
    }

    /// The timing of a frame scan of `fov` from the head angle `head_deg`, without checking
    /// the limits (what the stepper does with any pattern it is given).
    pub fn frame_timing(&self, head_deg: f64, fov: &FieldOfView) -> WindowTiming {
        let (line_s, limit) = self.line_s(fov.theta_step_deg, fov.phi_step_deg);
        WindowTiming {
            slew_s: self.slew_s(head_deg, fov.phi_min_deg),
            line_s,
            limit,
            lines: count(fov.phi_min_deg, fov.phi_max_deg, fov.phi_step_deg),
            shots_per_line: count(fov.theta_min_deg, fov.theta_max_deg, fov.theta_step_deg),
        }
    }

    /// Checks `fov` against the scanner's limits (what the control port refuses) and returns
    /// its timing from the head angle `head_deg`.
    pub fn check_window(
        &self,
        head_deg: f64,
        fov: &FieldOfView,
    ) -> Result<WindowTiming, WindowError> {
        let values = [
            fov.theta_min_deg,
            fov.theta_max_deg,
            fov.theta_step_deg,
            fov.phi_min_deg,
            fov.phi_max_deg,
            fov.phi_step_deg,
            head_deg,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(WindowError::NotFinite);
        }
        check_step(Axis::Theta, fov.theta_step_deg, self.theta_step_deg)?;
        check_step(Axis::Phi, fov.phi_step_deg, self.phi_step_deg)?;
        let free = self.free_line_s(fov.theta_step_deg);
        if free * self.line_rate_min_hz > 1.0 + REL_TOL {
            return Err(WindowError::LineTooSlow {
                step_deg: fov.theta_step_deg,
                line_s: free,
                min_hz: self.line_rate_min_hz,
            });
        }
        let [lo, hi] = self.line_field_deg;
        let tol = REL_TOL * self.line_field_span_deg();
        if !(fov.theta_max_deg >= fov.theta_min_deg
            && fov.theta_min_deg >= lo - tol
            && fov.theta_max_deg <= hi + tol)
        {
            return Err(WindowError::ThetaRange {
                theta_min_deg: fov.theta_min_deg,
                theta_max_deg: fov.theta_max_deg,
                field_min_deg: lo,
                field_max_deg: hi,
            });
        }
        let phi_tol = REL_TOL * 360.0;
        if !((0.0..360.0).contains(&fov.phi_min_deg)
            && fov.phi_max_deg >= fov.phi_min_deg
            && fov.phi_max_deg <= fov.phi_min_deg + 360.0 + phi_tol)
        {
            return Err(WindowError::PhiRange {
                phi_min_deg: fov.phi_min_deg,
                phi_max_deg: fov.phi_max_deg,
            });
        }
        Ok(self.frame_timing(head_deg, fov))
    }
}

fn check_step(axis: Axis, step_deg: f64, [min, max]: [f64; 2]) -> Result<(), WindowError> {
    if step_deg <= 0.0 {
        Err(WindowError::StepNotPositive { axis, step_deg })
    } else if step_deg < min * (1.0 - REL_TOL) {
        Err(WindowError::StepTooFine {
            axis,
            step_deg,
            min_deg: min,
        })
    } else if step_deg > max * (1.0 + REL_TOL) {
        Err(WindowError::StepTooCoarse {
            axis,
            step_deg,
            max_deg: max,
        })
    } else {
        Ok(())
    }
}

/// Number of grid positions `min, min + step, ...` up to `max` (at least one).
pub(crate) fn count(min: f64, max: f64, step: f64) -> u32 {
    let n = ((max - min) / step + 1e-9).floor();
    if n.is_finite() && n > 0.0 {
        (n as u32).saturating_add(1)
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vz400() -> ScanMechanics {
        ScanMechanics {
            measurement_rate_hz: 122_000.0,
            line_rate_min_hz: 3.0,
            line_rate_max_hz: 120.0,
            head_rate_max_deg_s: 60.0,
            line_field_deg: [30.0, 130.0],
            theta_step_deg: [0.0024, 0.288],
            phi_step_deg: [0.0024, 0.5],
        }
    }

    fn fov(step: f64, phi_step: f64) -> FieldOfView {
        FieldOfView {
            theta_min_deg: 50.0,
            theta_max_deg: 110.0,
            theta_step_deg: step,
            phi_min_deg: 0.0,
            phi_max_deg: 360.0,
            phi_step_deg: phi_step,
        }
    }

    #[test]
    fn each_limit_sets_the_line_in_its_range() {
        let m = vz400();
        let (l, k) = m.line_s(0.04, 0.04);
        assert_eq!(k, LineLimit::Shots);
        assert!((l - 2500.0 / 122_000.0).abs() < 1e-12);
        assert_eq!(m.line_s(0.1, 0.1), (1.0 / 120.0, LineLimit::LineRate));
        let (l, k) = m.line_s(0.288, 0.5);
        assert_eq!(k, LineLimit::LineRate, "0.5 deg at 60 deg/s is 1/120 s too");
        assert!((l - 1.0 / 120.0).abs() < 1e-15);
        let (l, k) = m.line_s(0.2, 0.6);
        assert_eq!(k, LineLimit::HeadRate);
        assert!((l - 0.01).abs() < 1e-15);
    }

    #[test]
    fn the_minimum_step_is_where_the_line_reaches_three_per_second() {
        let m = vz400();
        let min = 100.0 * 3.0 / 122_000.0; // 0.002459 deg
        assert!(m.check_window(0.0, &fov(min * 1.001, 0.1)).is_ok());
        match m.check_window(0.0, &fov(0.0024, 0.1)) {
            Err(WindowError::LineTooSlow { line_s, .. }) => {
                assert!((line_s - 100.0 / 0.0024 / 122_000.0).abs() < 1e-12)
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            m.check_window(0.0, &fov(0.002, 0.1)),
            Err(WindowError::StepTooFine {
                axis: Axis::Theta,
                ..
            })
        ));
        assert!(matches!(
            m.check_window(0.0, &fov(0.3, 0.1)),
            Err(WindowError::StepTooCoarse {
                axis: Axis::Theta,
                ..
            })
        ));
        assert!(matches!(
            m.check_window(0.0, &fov(0.1, 0.6)),
            Err(WindowError::StepTooCoarse {
                axis: Axis::Phi,
                ..
            })
        ));
    }

    #[test]
    fn ranges_outside_the_field_or_the_revolution_are_refused() {
        let m = vz400();
        let mut f = fov(0.1, 0.1);
        f.theta_min_deg = 20.0;
        assert!(matches!(
            m.check_window(0.0, &f),
            Err(WindowError::ThetaRange { .. })
        ));
        let mut f = fov(0.1, 0.1);
        f.phi_min_deg = 355.0;
        f.phi_max_deg = 365.0;
        let t = m.check_window(0.0, &f).unwrap();
        assert_eq!(t.lines, 101);
        assert!((t.slew_s - 5.0 / 60.0).abs() < 1e-12, "the shorter way");
        f.phi_max_deg = 715.1;
        assert!(matches!(
            m.check_window(0.0, &f),
            Err(WindowError::PhiRange { .. })
        ));
        f.phi_min_deg = 360.0;
        f.phi_max_deg = 361.0;
        assert!(matches!(
            m.check_window(0.0, &f),
            Err(WindowError::PhiRange { .. })
        ));
        f.phi_min_deg = f64::NAN;
        assert_eq!(m.check_window(0.0, &f), Err(WindowError::NotFinite));
    }

    #[test]
    fn slews_take_the_shorter_way() {
        assert_eq!(ScanMechanics::slew_delta_deg(350.0, 10.0), 20.0);
        assert_eq!(ScanMechanics::slew_delta_deg(10.0, 350.0), -20.0);
        assert_eq!(ScanMechanics::slew_delta_deg(90.0, 0.0), -90.0);
        assert_eq!(ScanMechanics::slew_delta_deg(360.0, 0.0), 0.0);
        assert!((vz400().slew_s(90.0, 0.0) - 1.5).abs() < 1e-15);
    }

    #[test]
    fn errors_read_as_one_sentence_without_debug_text() {
        let m = vz400();
        let e = m
            .check_window(0.0, &fov(0.0024, 0.1))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "the theta step 0.0024 deg needs a line of 0.3415 s, slower than the mirror's \
             slowest of 3 lines/s"
        );
    }
}
