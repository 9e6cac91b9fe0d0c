//! Faults of a time window each (`[[faults.window]]`): read from TOML beside the old switches,
//! checked, and applied only inside their windows by the steppers.

use onesite_rxp::{Measurement, RxpReader};
use onesite_sim::gnss::{GnssEvent, GnssSim};
use onesite_sim::scanner::ScannerSim;
use onesite_sim::scenario::{FaultKind, FaultWindow, FieldOfView};
use onesite_sim::trajectory::Trajectory;
use onesite_sim::Scenario;

fn small_text() -> String {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).unwrap()
}

fn small() -> Scenario {
    Scenario::from_toml_str(&small_text()).unwrap()
}

#[test]
fn windows_read_from_toml_beside_the_old_switches() {
    let text = format!(
        "{}\n[faults]\ncreep_mps = 0.01\nsplit_writes = true\n\n\
         [[faults.window]]\nkind = \"corrupt\"\nfrom_s = 10.0\nduration_s = 5.0\nrate = 1e-5\n\n\
         [[faults.window]]\nkind = \"occlude\"\nfrom_s = 30.0\nduration_s = 20.0\ntargets = [\"T02\", \"T01\"]\n\n\
         [[faults.window]]\nkind = \"disconnect\"\nfrom_s = 40.0\nduration_s = 20.0\nfraction = 0.5\n",
        small_text()
    );
    let sc = Scenario::from_toml_str(&text).unwrap();
    let f = &sc.faults;
    assert_eq!(f.creep_mps, 0.01);
    assert!(f.split_at(0.0) && f.split_at(1e5));
    assert_eq!(f.windows.len(), 3);
    assert_eq!(f.corrupt_rate_at(12.0), 1e-5);
    assert_eq!(f.corrupt_rate_at(15.0), 0.0);
    assert_eq!(
        f.occluded_at(35.0),
        vec!["T01".to_owned(), "T02".to_owned()]
    );
    assert!(f.occluded_at(50.0).is_empty());
    assert_eq!(f.occlusion_sets().len(), 2);
    assert_eq!(f.disconnect_at(45.0), Some((3, 0.5)));
    assert_eq!(f.disconnect_at(39.0), None);
    // The file round-trips (the truth file serialises the faults).
    let back: Scenario = toml::from_str(&toml::to_string(&sc).unwrap()).unwrap();
    assert_eq!(back.faults, sc.faults);
}

#[test]
fn bad_windows_are_refused_naming_the_field() {
    let mut sc = small();
    let cases = [
        (
            FaultWindow::new(FaultKind::Corrupt, 0.0, 1.0),
            "faults.window.rate",
        ),
        (
            FaultWindow::new(FaultKind::Stall, 0.0, -1.0),
            "faults.window.duration_s",
        ),
        (
            FaultWindow::new(FaultKind::Stall, f64::NAN, 1.0),
            "faults.window.duration_s",
        ),
        (
            FaultWindow {
                fraction: Some(1.0),
                ..FaultWindow::new(FaultKind::Disconnect, 0.0, 1.0)
            },
            "faults.window.fraction",
        ),
        (
            FaultWindow {
                targets: vec!["T99".into()],
                ..FaultWindow::new(FaultKind::Occlude, 0.0, 1.0)
            },
            "faults.window.targets",
        ),
        (
            FaultWindow::new(FaultKind::Creep, 0.0, 1.0),
            "faults.window.speed_mps",
        ),
    ];
    for (w, field) in cases {
        sc.faults.windows = vec![w.clone()];
        let e = sc.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{w:?}: {e}");
    }
}

#[test]
fn two_pps_windows_remove_the_edges_in_both_and_only_there() {
    let mut sc = small();
    sc.faults.windows = vec![
        FaultWindow::new(FaultKind::PpsLost, 5.0, 3.0),
        FaultWindow::new(FaultKind::PpsLost, 20.0, 2.0),
    ];
    let mut g = GnssSim::new(&sc, 3);
    let edges: Vec<f64> = g
        .advance_to(30.0)
        .into_iter()
        .filter_map(|e| match e {
            GnssEvent::Pps { t_s, .. } => Some(t_s),
            _ => None,
        })
        .collect();
    assert!(edges
        .iter()
        .all(|t| !(5.0..8.0).contains(t) && !(20.0..22.0).contains(t)));
    assert_eq!(edges.len(), 30 - 3 - 2);
}

#[test]
fn creep_windows_move_only_the_stops_they_overlap() {
    let mut sc = small();
    let tr = Trajectory::from_scenario(&sc);
    let cal = tr.segments[tr.calibration_stop().unwrap()];
    // Inside the calibration stop only: the first stop (alignment) stays still.
    sc.faults.windows = vec![FaultWindow {
        speed_mps: Some(0.02),
        ..FaultWindow::new(FaultKind::Creep, cal.t0_s + 30.0, 1.0)
    }];
    let tr = Trajectory::from_scenario(&sc);
    let moved =
        |t0: f64| (tr.state_at(t0 + 11.0).position_s - tr.state_at(t0 + 1.0).position_s).norm();
    assert!((moved(cal.t0_s) - 0.2).abs() < 1e-9);
    assert_eq!(moved(0.0), 0.0);
}

fn fov() -> FieldOfView {
    FieldOfView {
        theta_min_deg: 60.0,
        theta_max_deg: 100.0,
        theta_step_deg: 0.1,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_step_deg: 1.0,
    }
}

/// Echoes of a frame scan started at 28 s (in the calibration stop) with reflectance above
/// 0 dB (the retro-reflective targets; the walls and ground lie below -5 dB).
fn bright_echoes(sc: &Scenario) -> usize {
    let mut sim = ScannerSim::new(sc, 3);
    let mut bytes = sim.stream_header();
    let mut run_to = |sim: &mut ScannerSim, t_s: f64| {
        while sim.time_s() < t_s {
            let t = (sim.time_s() + 0.137).min(t_s);
            bytes.extend_from_slice(&sim.advance_to(t));
        }
    };
    run_to(&mut sim, 28.0);
    sim.start_frame_scan(fov());
    run_to(&mut sim, 36.0);
    let mut r = RxpReader::new();
    let mut n = 0;
    let mut count = |m: Measurement| {
        if let Measurement::Echo(e) = m {
            if e.reflectance_db > 0.0 {
                n += 1;
            }
        }
    };
    while let Some(m) = r.decode(&mut bytes).unwrap() {
        count(m);
    }
    while let Some(m) = r.decode_eof(&mut bytes).unwrap() {
        count(m);
    }
    n
}

#[test]
fn an_occlusion_window_hides_its_targets_only_during_the_window() {
    let all: Vec<String> = small().site.targets.iter().map(|t| t.id.clone()).collect();
    let clean = bright_echoes(&small());
    assert!(clean > 0, "the scan sees no target");
    let with = |from_s: f64| {
        let mut sc = small();
        sc.faults.windows = vec![FaultWindow {
            targets: all.clone(),
            ..FaultWindow::new(FaultKind::Occlude, from_s, 20.0)
        }];
        bright_echoes(&sc)
    };
    // A window after the scan changes nothing; one over it hides every target (the clutter's
    // reflectors stay).
    assert_eq!(with(100.0), clean);
    let hidden = with(20.0);
    assert!(hidden < clean, "{hidden} of {clean}");
    let mut switch = small();
    switch.faults.occluded_targets = all.clone();
    assert_eq!(hidden, bright_echoes(&switch));
}
