//! The calibration report: one self-contained HTML page (inline CSS and SVG; no script, no
//! font, nothing fetched) made from a calibration file and the previous one in `history/`.
//!
//! Pure: [`render`] turns a [`Report`] into the page; [`find_previous`] is the only part that
//! reads the file system. Values the file does not hold are shown as "not recorded".

mod history;
pub mod html;
pub mod plots;
pub mod sections;
pub mod svg;

pub use history::{find_previous, history_dir};

use crate::calib::file::CalibrationFile;
use crate::calib::provenance::Tolerances;

/// An earlier calibration to compare with.
#[derive(Debug, Clone)]
pub struct Previous {
    /// Where it was read from.
    pub path: String,
    /// The file.
    pub file: CalibrationFile,
}

/// Everything the page shows.
#[derive(Debug, Clone)]
pub struct Report<'a> {
    /// The calibration.
    pub file: &'a CalibrationFile,
    /// Its path, as shown.
    pub file_name: String,
    /// The limits of the verdicts.
    pub tolerances: Tolerances,
    /// Where the tolerances came from, as a phrase ("the defaults", "site.toml"...).
    pub tolerance_source: String,
    /// The previous calibration, when `history/` has one.
    pub previous: Option<Previous>,
    /// The folder searched for it, as shown.
    pub history_dir: Option<String>,
}

impl<'a> Report<'a> {
    /// A report of `file` judged against the tolerances it records (or the defaults), with
    /// no previous calibration.
    pub fn new(file: &'a CalibrationFile, file_name: &str) -> Self {
        let (tolerances, tolerance_source) = match file.tolerances {
            Some(t) => (t, "as recorded in the calibration file".to_owned()),
            None => (
                Tolerances::default(),
                "the defaults (none recorded in the calibration file)".to_owned(),
            ),
        };
        Self {
            file,
            file_name: file_name.to_owned(),
            tolerances,
            tolerance_source,
            previous: None,
            history_dir: None,
        }
    }
}

/// The HTML page.
pub fn render(r: &Report<'_>) -> String {
    use html::{escape, section};
    let f = r.file;
    let checks = sections::checks(r);
    let failed: Vec<&str> = checks
        .iter()
        .filter(|c| !c.pass)
        .map(|c| c.what.as_str())
        .collect();
    let verdict = if failed.is_empty() {
        r#"<p class="verdict"><span class="pass">pass</span> every parameter and quality figure is within its tolerance.</p>"#.to_owned()
    } else {
        format!(
            r#"<p class="verdict"><span class="fail">fail</span> outside the tolerance: {}.</p>"#,
            escape(&failed.join(", "))
        )
    };
    let title = format!(
        "onesite calibration report: {}, {}",
        f.calibration.site, f.calibration.created
    );
    let head = format!(
        "<h1>{}</h1><p>{} stop(s), {} targets used, residual RMS {} mm; computed by {}.</p>{verdict}",
        escape(&title),
        f.calibration.stops,
        f.quality.targets_used,
        escape(&html::num(1e3 * f.quality.residual_rms_m, 2)),
        escape(&f.calibration.software),
    );
    let scale_text = match plots::arrow_scale(f) {
        Some((px_per_mm, _)) => format!(
            "Residual arrows (green) at {} px per mm on both plots (scale bar in the corner).",
            html::num(px_per_mm, 2)
        ),
        None => "No residuals recorded: no arrows.".into(),
    };
    let legend = format!(
        "<p class=\"note\"><span style=\"color:{}\">&#9679;</span> used, \
         <span style=\"color:{}\">&#9679;</span> matched but rejected, \
         <span style=\"color:{}\">&#9675;</span> not detected (where the survey and the solution put it), \
         <span style=\"color:{}\">&#9679;</span> extracted, matched to none, \
         <span style=\"color:{}\">&#215;</span> rejected cluster. {}</p>",
        svg::COLOUR_USED,
        svg::COLOUR_NOT_USED,
        svg::COLOUR_NOT_USED,
        svg::COLOUR_UNMATCHED,
        svg::COLOUR_REJECTED,
        escape(&scale_text)
    );
    let figures = format!(
        "<div class=\"plots\"><figure>{}<figcaption>{}</figcaption></figure>\
         <figure>{}<figcaption>{}</figcaption></figure></div>{legend}",
        plots::panorama(f),
        escape(
            "Panorama of the scanner frame l: theta (zenith angle) down, phi across. Arrows: the \
             residual taken into l, its components along phi and theta (the radial part is not \
             drawn)."
        ),
        plots::plan_view(f),
        escape(
            "Plan view of the vehicle frame v from above: x forward up the page, y right; each \
             stop's targets in that stop's v. Arrows: the residual's x and y components."
        ),
    );
    let body = [
        head,
        sections::mounting(r),
        section(
            "plots",
            "Targets on the panorama and in plan view",
            &figures,
        ),
        sections::targets(r),
        sections::rejected(r),
        sections::change(r),
        sections::inputs(r),
    ]
    .concat();
    html::page(&title, &body)
}
