//! The calibration report from a real calibration: `onesite calibrate --report` and
//! `onesite report` on files written by `onesite-sim capture` (the `small` scenario, one
//! stop), twice so that `history/` holds the previous calibration. Checked: the SVG content
//! (markers where the targets are, labels, arrows, scale bar, axes), the tables, the inputs
//! (SHA-256 computed here independently, the scanner's serial), escaping, "not recorded" for
//! an older file, pass/fail against a site's tolerances, and the page rendered by headless
//! Chromium (skipped with a printed reason when no Chromium can be found).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use onesite::calib::file::CalibrationFile;
use onesite::report::plots::theta_phi_deg;
use onesite::report::svg::{COLOUR_ARROW, COLOUR_USED};
use onesite::report::{render, Previous, Report};
use onesite_sim::capture::capture;
use onesite_sim::Scenario;
use sha2::{Digest, Sha256};

struct Fixture {
    dir: PathBuf,
    cal: PathBuf,
    /// Written by `calibrate --report` (second run).
    report: PathBuf,
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn calibrate(dir: &Path, cal: &Path, created: &str, report: Option<&Path>) -> Output {
    let mut args: Vec<std::ffi::OsString> = vec!["calibrate".into(), "--scene".into()];
    args.push(dir.join("scan.rxp").into());
    args.push("--pos".into());
    args.push(dir.join("pos.bin").into());
    args.push("--targets".into());
    args.push(dir.join("targets_ecef.csv").into());
    args.push("-o".into());
    args.push(cal.into());
    args.push("--created".into());
    args.push(created.into());
    if let Some(r) = report {
        args.push("--report".into());
        args.push(r.into());
    }
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    run(&refs)
}

/// One capture and two calibrations, shared by the tests of this file.
fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_html");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let sc = Scenario::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml"),
        )
        .unwrap();
        capture(&sc, 1).unwrap().write_to(&dir).unwrap();
        let cal = dir.join("cal/calibration.toml");
        let report = dir.join("cal/calibration-report.html");
        calibrate(&dir, &cal, "2026-12-12T10:00:00Z", None);
        let out = calibrate(&dir, &cal, "2026-12-13T10:00:00Z", Some(&report));
        assert!(String::from_utf8_lossy(&out.stdout).contains("report written"));
        Fixture { dir, cal, report }
    })
}

fn sha256_hex(path: &Path) -> String {
    Sha256::digest(std::fs::read(path).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The `<svg>...</svg>` elements of a page.
fn svgs(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(a) = rest.find("<svg") {
        let b = rest[a..].find("</svg>").unwrap() + a + 6;
        out.push(&rest[a..b]);
        rest = &rest[b..];
    }
    out
}

/// The value of attribute `name` in the tag starting at `tag`.
fn attr(tag: &str, name: &str) -> f64 {
    let key = format!(" {name}=\"");
    let a = tag.find(&key).unwrap() + key.len();
    let b = tag[a..].find('"').unwrap() + a;
    tag[a..b].parse().unwrap()
}

/// `(label, cx, cy)` of every marker circle of class `class` followed by its label.
fn markers(svg: &str, class: &str) -> Vec<(String, f64, f64)> {
    let key = format!("<circle class=\"{class}\"");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(a) = rest.find(&key) {
        let tag_end = rest[a..].find("/>").unwrap() + a;
        let tag = &rest[a..tag_end];
        let (cx, cy) = (attr(tag, "cx"), attr(tag, "cy"));
        let after = &rest[tag_end..];
        let t = after.find("<text class=\"mark\"").unwrap();
        let open = after[t..].find('>').unwrap() + t + 1;
        let close = after[open..].find("</text>").unwrap() + open;
        out.push((after[open..close].to_owned(), cx, cy));
        rest = &rest[tag_end..];
    }
    out
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

#[test]
fn the_report_shows_the_calibration_its_plots_and_inputs() {
    let f = fixture();
    let file = CalibrationFile::read(&f.cal).unwrap();
    let html = std::fs::read_to_string(&f.report).unwrap();

    // Self-contained: nothing fetched, no script.
    assert!(!html.contains("<script") && !html.contains("src=") && !html.contains("url("));
    assert!(!html.contains("https://"));
    assert_eq!(
        count(&html, "http://"),
        count(&html, "xmlns=\"http://www.w3.org/2000/svg\"")
    );
    let plots = svgs(&html);
    assert_eq!(plots.len(), 2, "panorama and plan view");
    let (pano, plan) = (plots[0], plots[1]);
    assert!(pano.contains("phi (deg") && pano.contains("theta (deg"));
    assert!(plan.contains("y (m, right)") && plan.contains("x (m, forward)"));

    let used: Vec<_> = file.targets.iter().filter(|t| t.used).collect();
    assert!(used.len() >= 6);
    assert_eq!(used.len() as u32, file.quality.targets_used);
    let with_residual = file
        .targets
        .iter()
        .filter(|t| t.residual_m.is_some())
        .count();
    for svg in [pano, plan] {
        // One arrow per residual and one in the scale bar; ticks on both axes.
        assert_eq!(count(svg, "<line class=\"arrow\""), with_residual + 1);
        assert!(svg.contains("residual ") && svg.contains(" mm</text>"));
        assert!(count(svg, "<text class=\"tick\"") >= 6);
        assert_eq!(markers(svg, "target used").len(), used.len());
    }
    // Rejected clusters (the scenario's road sign, licence plate...) on both plots and listed
    // with their test.
    assert!(!file.rejected_clusters.is_empty());
    assert_eq!(
        count(pano, "class=\"cluster\""),
        file.rejected_clusters.len()
    );
    for c in &file.rejected_clusters {
        assert!(html.contains(&format!("<td>{}</td>", c.test)), "{}", c.test);
    }

    // Markers where the targets are: page x grows with phi on the panorama, and with y_v in
    // plan view, page y falls as x_v grows.
    let by_id = |id: &str| used.iter().find(|t| t.id == id).unwrap();
    let pano_marks = markers(pano, "target used");
    for a in &pano_marks {
        for b in &pano_marks {
            let (ta, pa) = theta_phi_deg(&Vector3::from(by_id(&a.0).scanner_xyz_m.unwrap()));
            let (tb, pb) = theta_phi_deg(&Vector3::from(by_id(&b.0).scanner_xyz_m.unwrap()));
            // Phi is continuous on the plot across 0/360 where the targets straddle it.
            let d = (pb - pa + 180.0).rem_euclid(360.0) - 180.0;
            if d > 1.0 && d < 90.0 {
                assert!(a.1 < b.1, "{} {} phi {pa} {pb}", a.0, b.0);
            }
            if ta + 1.0 < tb {
                assert!(a.2 < b.2, "{} {} theta {ta} {tb}", a.0, b.0);
            }
        }
    }
    let plan_marks = markers(plan, "target used");
    for a in &plan_marks {
        for b in &plan_marks {
            let (va, vb) = (
                by_id(&a.0).vehicle_xyz_m.unwrap(),
                by_id(&b.0).vehicle_xyz_m.unwrap(),
            );
            if va[1] + 0.1 < vb[1] {
                assert!(a.1 < b.1);
            }
            if va[0] + 0.1 < vb[0] {
                assert!(a.2 > b.2);
            }
        }
    }

    // Parameters with both sigmas and verdicts against the recorded (default) tolerances.
    assert!(file.tolerances.is_some());
    assert!(html.contains("Mounting parameters") && html.contains("precision sigma"));
    assert_eq!(
        count(&html, "<span class=\"pass\">pass</span>")
            + count(&html, "<span class=\"fail\">fail</span>"),
        8 + 1
    );
    assert!(html.contains(&format!("{:.4}", file.mounting.lever_arm_m[0])));
    // Per-target table: every row.
    assert_eq!(
        count(&html, "<table class=\"targets\">"),
        1,
        "one target table"
    );
    let target_table = &html[html.find("<table class=\"targets\">").unwrap()..];
    let target_table = &target_table[..target_table.find("</table>").unwrap()];
    assert_eq!(count(target_table, "<tr>"), file.targets.len() + 1);

    // The previous calibration from history/.
    assert!(html.contains("Previous: ") && html.contains("history"));
    assert!(html.contains("2026-12-12T10:00:00Z"));

    // Inputs: sizes and SHA-256 of the files read, the scanner's identity, GPS times.
    for name in ["scan.rxp", "pos.bin", "targets_ecef.csv"] {
        let p = f.dir.join(name);
        assert!(html.contains(&sha256_hex(&p)), "{name}");
        let len = std::fs::metadata(&p).unwrap().len();
        assert!(
            html.contains(&format!("<td class=\"n\">{len}</td>")),
            "{name}"
        );
    }
    assert!(html.contains("VZ-400 serial S9999400"));
    assert!(html.contains("POS identity") && html.contains("not recorded"));
    assert!(html.contains(" UTC</td>") && html.contains("week "));
    assert!(html.contains(onesite::calib::SOFTWARE));

    // `onesite report` writes the same page from the file alone.
    let again = f.dir.join("again.html");
    let mut args: Vec<std::ffi::OsString> = vec!["report".into(), f.cal.clone().into()];
    args.push("-o".into());
    args.push(again.clone().into());
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    run(&refs);
    assert_eq!(std::fs::read_to_string(&again).unwrap(), html);
}

#[test]
fn a_site_with_tight_tolerances_fails_the_lever_arm() {
    let f = fixture();
    let site = f.dir.join("tight.toml");
    std::fs::write(
        &site,
        "name = \"tight\"\ntarget_radius_m = 0.05\n[tolerances]\nlever_arm_sigma_m = 1e-7\n",
    )
    .unwrap();
    let out = f.dir.join("tight.html");
    let mut args: Vec<std::ffi::OsString> = vec!["report".into(), f.cal.clone().into()];
    args.extend([
        "--site".into(),
        site.clone().into(),
        "-o".into(),
        out.clone().into(),
    ]);
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    run(&refs);
    let html = std::fs::read_to_string(&out).unwrap();
    assert!(html.contains("<span class=\"fail\">fail</span> outside the tolerance: lever arm x accuracy, lever arm y accuracy, lever arm z accuracy."), "{html}");
    assert!(html.contains("from the site file"));
}

#[test]
fn text_is_escaped_and_missing_records_are_said() {
    let f = fixture();
    let mut file = CalibrationFile::read(&f.cal).unwrap();
    file.calibration.site = "<script>alert('x')</script>".into();
    file.targets[0].id = "T\"<&>".into();
    file.targets[1].reason = "<b>bold</b>".into();
    let html = render(&Report::new(&file, "a<b>.toml"));
    assert!(!html.contains("<script") && !html.contains("<b>"));
    assert!(html.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;"));
    assert!(html.contains("T&quot;&lt;&amp;&gt;") && html.contains("a&lt;b&gt;.toml"));

    // A file from before the report's sections: said, not invented.
    file.inputs = Default::default();
    file.rejected_clusters.clear();
    file.tolerances = None;
    let html = render(&Report::new(&file, "old.toml"));
    assert!(html.contains("Input files: not recorded."));
    assert!(html.contains("Stops: not recorded."));
    assert!(html.contains("Rejected clusters: not recorded"));
    assert!(html.contains("the defaults (none recorded in the calibration file)"));
    assert!(html.contains("No earlier calibration found"));
}

#[test]
fn a_coarse_fine_stop_shows_each_targets_fine_step_and_coarse_points() {
    let f = fixture();
    let mut file = CalibrationFile::read(&f.cal).unwrap();
    let table_of = |html: &str| {
        let t = &html[html.find("<table class=\"targets\">").unwrap()..];
        t[..t.find("</table>").unwrap()].to_owned()
    };
    // a panorama stop: no such columns
    let table = table_of(&render(&Report::new(&file, "cal.toml")));
    assert!(!table.contains("fine step"), "{table}");
    file.targets[0].fine_step_deg = Some(0.0123);
    file.targets[0].coarse_points = Some(5);
    let table = table_of(&render(&Report::new(&file, "cal.toml")));
    assert!(
        table.contains("<th>fine step (deg)</th><th>coarse points</th>"),
        "{table}"
    );
    let row = &table[table.find("<tbody>").unwrap()..];
    let row = &row[..row.find("</tr>").unwrap()];
    assert!(
        row.contains("<td class=\"n\">0.0123</td><td class=\"n\">5</td>"),
        "{row}"
    );
    // every row has as many cells as the header
    let header_cells = count(&table[..table.find("</thead>").unwrap()], "<th>");
    for r in table.split("<tr>").skip(2) {
        assert_eq!(count(r, "<td"), header_cells, "{r}");
    }
}

#[test]
fn the_change_is_in_mm_and_degrees() {
    let f = fixture();
    let file = CalibrationFile::read(&f.cal).unwrap();
    let mut prev = file.clone();
    prev.mounting.lever_arm_m[0] += 0.005;
    prev.mounting.boresight_deg[2] -= 0.02;
    let mut report = Report::new(&file, "cal.toml");
    report.previous = Some(Previous {
        path: "history/calibration.old.toml".into(),
        file: prev,
    });
    let html = render(&report);
    let table = &html[html.find("<table class=\"change\">").unwrap()..];
    let table = &table[..table.find("</table>").unwrap()];
    assert!(table.contains("<td>lever arm x</td>"));
    assert!(
        table.contains("<td class=\"n\">-5.00</td><td>mm</td>"),
        "{table}"
    );
    assert!(
        table.contains("<td class=\"n\">0.0200</td><td>deg</td>"),
        "{table}"
    );
    // The 3D distance and the rotation between the two.
    assert!(
        table.contains("<td class=\"n\">5.00</td><td>mm</td>"),
        "{table}"
    );
}

/// Chromium's binary, if installed.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Pixels within `tol` of a `#rrggbb` colour.
fn near(px: &[u8], hex: &str, tol: i32) -> bool {
    let c = |k: usize| i32::from_str_radix(&hex[1 + 2 * k..3 + 2 * k], 16).unwrap();
    (0..3).all(|k| (i32::from(px[k]) - c(k)).abs() <= tol)
}

#[test]
fn headless_chromium_shows_the_plots() {
    let Some(browser) = chromium() else {
        println!("skipped: no chromium or chromium-browser on PATH (.ci/run installs Debian's)");
        return;
    };
    let f = fixture();
    let file = CalibrationFile::read(&f.cal).unwrap();
    let shot = f.dir.join("screenshot.png");
    let _ = std::fs::remove_file(&shot);
    let profile = f.dir.join("chromium-profile");
    let page = format!("file://{}", f.report.canonicalize().unwrap().display());
    let mut child = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1200,2000")
        .arg(&page)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(90) {
            let _ = child.kill();
            panic!("chromium took more than 90 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1200, 2000));
    let channels = info.color_type.samples();
    assert!(channels >= 3 && info.bit_depth == png::BitDepth::Eight);
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    let non_white = pixels
        .iter()
        .filter(|p| p[..3].iter().any(|&v| v < 235))
        .count();
    let marker = pixels.iter().filter(|p| near(p, COLOUR_USED, 8)).count();
    let arrow = pixels.iter().filter(|p| near(p, COLOUR_ARROW, 8)).count();
    let fraction = non_white as f64 / pixels.len() as f64;
    println!(
        "screenshot: {:.1} % non-white, {marker} marker pixels, {arrow} arrow pixels, {:.1} s",
        100.0 * fraction,
        start.elapsed().as_secs_f64()
    );
    assert!(
        fraction > 0.03,
        "blank page: {:.2} % non-white",
        100.0 * fraction
    );
    // Each used target is a filled disc of radius 5 px (about 78 px) on each plot.
    let used = file.quality.targets_used as usize;
    assert!(
        marker >= 2 * used * 40,
        "{marker} marker pixels for {used} targets"
    );
    assert!(arrow >= 20, "{arrow} arrow pixels");
}

#[test]
fn stop_times_at_the_i64_extremes_are_shown_not_an_overflow() {
    let f = fixture();
    let mut file = CalibrationFile::read(&f.cal).unwrap();
    // `[inputs]` is not checked against itself: a hand-edited file can hold any times.
    let stop = file
        .inputs
        .stops
        .first_mut()
        .expect("the fixture records its stop");
    stop.start_gps_ns = i64::MIN;
    stop.end_gps_ns = i64::MAX;
    let html = render(&Report::new(&file, "cal.toml"));
    // 2^64 - 1 ns.
    assert!(html.contains("18446744073.710"), "{html}");
}
