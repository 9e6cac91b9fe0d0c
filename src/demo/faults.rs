//! `--faults LIST`: comma-separated switches applied to the scenario before the simulators
//! start, e.g. `corrupt=1e-6,split,disconnect=0.4,pps-lost=60+20,creep=0.02,occlude=T03`.

use onesite_sim::scenario::{Faults, Window};

/// Why a fault list could not be read.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum FaultError {
    /// The switch is not known.
    #[error("unknown fault `{0}` (known: corrupt=RATE, split, stall=FROM+LEN, stall-scanner=FROM+LEN, disconnect=FRACTION, pps-lost=FROM+LEN, creep=M_PER_S, occlude=ID)")]
    Unknown(String),
    /// The switch needs a value, or its value is not a number.
    #[error("fault `{name}` needs {what}, got `{value}`")]
    BadValue {
        /// The switch.
        name: String,
        /// What it takes.
        what: &'static str,
        /// What was given.
        value: String,
    },
}

fn number(name: &str, value: Option<&str>, what: &'static str) -> Result<f64, FaultError> {
    value
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .ok_or_else(|| FaultError::BadValue {
            name: name.into(),
            what,
            value: value.unwrap_or("").into(),
        })
}

fn window(name: &str, value: Option<&str>) -> Result<Window, FaultError> {
    let bad = || FaultError::BadValue {
        name: name.into(),
        what: "FROM+LENGTH in seconds of simulated time",
        value: value.unwrap_or("").into(),
    };
    let (a, b) = value.and_then(|v| v.split_once('+')).ok_or_else(bad)?;
    let from_s = a.parse().map_err(|_| bad())?;
    let duration_s = b.parse().map_err(|_| bad())?;
    Ok(Window { from_s, duration_s })
}

/// Applies the switches of `list` to `faults`.
pub fn apply_faults(faults: &mut Faults, list: &str) -> Result<(), FaultError> {
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = match item.split_once('=') {
            Some((n, v)) => (n, Some(v)),
            None => (item, None),
        };
        match name {
            "corrupt" => faults.corrupt_byte_rate = number(name, value, "a byte rate like 1e-6")?,
            "split" => faults.split_writes = true,
            "stall" => faults.stall = Some(window(name, value)?),
            "stall-scanner" => faults.stall_scanner = Some(window(name, value)?),
            "disconnect" => {
                faults.disconnect_scan_at_fraction =
                    Some(number(name, value, "a fraction of the scan, 0 to 1")?)
            }
            "pps-lost" => faults.pps_lost = Some(window(name, value)?),
            "creep" => faults.creep_mps = number(name, value, "a speed in m/s")?,
            "occlude" => match value {
                Some(id) if !id.is_empty() => faults.occluded_targets.push(id.to_owned()),
                _ => {
                    return Err(FaultError::BadValue {
                        name: name.into(),
                        what: "a target id",
                        value: String::new(),
                    })
                }
            },
            other => return Err(FaultError::Unknown(other.to_owned())),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_switch_reads() {
        let mut f = Faults::default();
        apply_faults(
            &mut f,
            "corrupt=1e-6, split,stall=10+2,disconnect=0.5,pps-lost=60+20,creep=0.02,occlude=T03",
        )
        .unwrap();
        assert_eq!(f.corrupt_byte_rate, 1e-6);
        assert!(f.split_writes);
        assert_eq!(
            f.stall,
            Some(Window {
                from_s: 10.0,
                duration_s: 2.0
            })
        );
        assert_eq!(f.disconnect_scan_at_fraction, Some(0.5));
        assert_eq!(
            f.pps_lost,
            Some(Window {
                from_s: 60.0,
                duration_s: 20.0
            })
        );
        assert_eq!(f.creep_mps, 0.02);
        assert_eq!(f.occluded_targets, vec!["T03".to_owned()]);
    }

    #[test]
    fn bad_switches_say_what_they_take() {
        let mut f = Faults::default();
        assert_eq!(
            apply_faults(&mut f, "wobble"),
            Err(FaultError::Unknown("wobble".into()))
        );
        let e = apply_faults(&mut f, "corrupt=lots").unwrap_err();
        assert!(e.to_string().contains("byte rate"), "{e}");
        assert!(apply_faults(&mut f, "pps-lost=60").is_err());
    }
}
