//! Small inline-SVG plot helpers: a plot area mapping data to pixels, axes with ticks, markers,
//! arrows, labels and a scale bar. Every text goes through [`escape`]; numbers are written with
//! a fixed number of decimals (no NaN reaches the output: non-finite points are skipped).

use std::fmt::Write as _;

use super::html::escape;

/// Colour of the markers of targets in the solution.
pub const COLOUR_USED: &str = "#1f6fd1";
/// Colour of targets matched but not used (outliers), and of undetected targets.
pub const COLOUR_NOT_USED: &str = "#d1401f";
/// Colour of extracted targets matched to no surveyed one.
pub const COLOUR_UNMATCHED: &str = "#8a3fc4";
/// Colour of rejected clusters.
pub const COLOUR_REJECTED: &str = "#8c8c8c";
/// Colour of the residual arrows.
pub const COLOUR_ARROW: &str = "#0a8a3a";

/// Nice tick values covering `[lo, hi]`: about `target` steps of 1, 2 or 5 times a power of
/// ten, all inside the interval. Empty when the interval is not finite or not increasing.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    let step = nice_step((hi - lo) / target.max(1) as f64);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The value of 1, 2 or 5 times a power of ten nearest above `raw` (> 0).
pub fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let f = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    f * p
}

/// The value of 1, 2 or 5 times a power of ten nearest below `raw` (> 0).
pub fn nice_floor(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let f = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    f * p
}

/// A tick label without trailing zeros noise (`12`, `0.5`, `-0.25`).
fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// A data range along one axis, padded and never empty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lowest value.
    pub lo: f64,
    /// Highest value.
    pub hi: f64,
}

impl Range {
    /// The smallest range holding every finite value, grown by `pad` of its span on each
    /// side and to at least `min_span`; `[0, min_span]` when there is no finite value.
    pub fn of(values: impl IntoIterator<Item = f64>, pad: f64, min_span: f64) -> Self {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if lo > hi {
            return Self {
                lo: 0.0,
                hi: min_span,
            };
        }
        let span = hi - lo;
        let (mut lo, mut hi) = (lo - pad * span, hi + pad * span);
        if hi - lo < min_span {
            let mid = 0.5 * (lo + hi);
            lo = mid - 0.5 * min_span;
            hi = mid + 0.5 * min_span;
        }
        Self { lo, hi }
    }

    /// Span.
    pub fn span(&self) -> f64 {
        self.hi - self.lo
    }

    /// Clamped into `[lo, hi]`, keeping the span where it fits.
    pub fn clamped(self, lo: f64, hi: f64) -> Self {
        let span = self.span().min(hi - lo);
        let start = self.lo.max(lo).min(hi - span);
        Self {
            lo: start,
            hi: start + span,
        }
    }

    /// Grown about its middle to `span` (never shrunk).
    pub fn with_span(self, span: f64) -> Self {
        if span <= self.span() {
            return self;
        }
        let mid = 0.5 * (self.lo + self.hi);
        Self {
            lo: mid - 0.5 * span,
            hi: mid + 0.5 * span,
        }
    }
}

/// An SVG plot: a canvas of `width` x `height` px with a plot area inside the margins.
#[derive(Debug)]
pub struct Plot {
    width: f64,
    height: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    x: Range,
    y: Range,
    /// Whether y grows downwards on the page (zenith angle) rather than upwards.
    y_down: bool,
    body: String,
    title: String,
}

impl Plot {
    /// A plot of `x` against `y` on a `width` x `height` px canvas; `y_down`: larger y lower
    /// on the page.
    pub fn new(title: &str, width: f64, height: f64, x: Range, y: Range, y_down: bool) -> Self {
        Self {
            width,
            height,
            left: 64.0,
            right: 16.0,
            top: 28.0,
            bottom: 64.0,
            x,
            y,
            y_down,
            body: String::new(),
            title: title.to_owned(),
        }
    }

    /// Plot-area size in px (width, height), for callers choosing equal scales.
    pub fn area_px(width: f64, height: f64) -> (f64, f64) {
        (width - 64.0 - 16.0, height - 28.0 - 64.0)
    }

    /// Pixel x of a data x.
    pub fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x.lo) / self.x.span() * (self.width - self.left - self.right)
    }

    /// Pixel y of a data y.
    pub fn py(&self, y: f64) -> f64 {
        let f = (y - self.y.lo) / self.y.span();
        let f = if self.y_down { f } else { 1.0 - f };
        self.top + f * (self.height - self.top - self.bottom)
    }

    /// Whether a data point is inside the plot area.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x.is_finite()
            && y.is_finite()
            && x >= self.x.lo
            && x <= self.x.hi
            && y >= self.y.lo
            && y <= self.y.hi
    }

    /// The frame, grid lines, ticks with labels and the axis labels.
    pub fn axes(&mut self, x_label: &str, y_label: &str) {
        let (l, t) = (self.left, self.top);
        let (r, b) = (self.width - self.right, self.height - self.bottom);
        let mut s = String::new();
        let _ = write!(
            s,
            r##"<rect class="area" x="{l:.1}" y="{t:.1}" width="{:.1}" height="{:.1}"/>"##,
            r - l,
            b - t
        );
        let xt = nice_ticks(self.x.lo, self.x.hi, 8);
        let x_step = xt.get(1).map(|v| v - xt[0]).unwrap_or(1.0);
        for v in &xt {
            let x = self.px(*v);
            let _ = write!(
                s,
                r##"<line class="grid" x1="{x:.1}" y1="{t:.1}" x2="{x:.1}" y2="{b:.1}"/><line class="tick" x1="{x:.1}" y1="{b:.1}" x2="{x:.1}" y2="{:.1}"/><text class="tick" x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                b + 5.0,
                b + 18.0,
                escape(&tick_label(*v, x_step))
            );
        }
        let yt = nice_ticks(self.y.lo, self.y.hi, 6);
        let y_step = yt.get(1).map(|v| v - yt[0]).unwrap_or(1.0);
        for v in &yt {
            let y = self.py(*v);
            let _ = write!(
                s,
                r##"<line class="grid" x1="{l:.1}" y1="{y:.1}" x2="{r:.1}" y2="{y:.1}"/><line class="tick" x1="{:.1}" y1="{y:.1}" x2="{l:.1}" y2="{y:.1}"/><text class="tick" x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                l - 5.0,
                l - 8.0,
                y + 4.0,
                escape(&tick_label(*v, y_step))
            );
        }
        let _ = write!(
            s,
            r##"<text class="label" x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text class="label" transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">{}</text>"##,
            0.5 * (l + r),
            b + 38.0,
            escape(x_label),
            16.0,
            0.5 * (t + b),
            escape(y_label)
        );
        let _ = write!(
            s,
            r##"<text class="title" x="{l:.1}" y="18">{}</text>"##,
            escape(&self.title)
        );
        self.body.insert_str(0, &s);
    }

    /// A filled (or, with `hollow`, outlined) circle marker of radius `r` px at a data point.
    pub fn circle(&mut self, x: f64, y: f64, r: f64, colour: &str, hollow: bool, class: &str) {
        if !self.contains(x, y) {
            return;
        }
        let (cx, cy) = (self.px(x), self.py(y));
        let fill = if hollow { "none" } else { colour };
        let _ = write!(
            self.body,
            r##"<circle class="{}" cx="{cx:.1}" cy="{cy:.1}" r="{r:.1}" fill="{fill}" stroke="{colour}" stroke-width="1.5"/>"##,
            escape(class)
        );
    }

    /// An x-shaped marker of half size `r` px.
    pub fn cross(&mut self, x: f64, y: f64, r: f64, colour: &str, class: &str) {
        if !self.contains(x, y) {
            return;
        }
        let (cx, cy) = (self.px(x), self.py(y));
        let _ = write!(
            self.body,
            r##"<path class="{}" d="M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}" stroke="{colour}" stroke-width="1.5" fill="none"/>"##,
            escape(class),
            cx - r,
            cy - r,
            cx + r,
            cy + r,
            cx - r,
            cy + r,
            cx + r,
            cy - r
        );
    }

    /// A square marker of half size `r` px.
    pub fn square(&mut self, x: f64, y: f64, r: f64, colour: &str, class: &str) {
        if !self.contains(x, y) {
            return;
        }
        let (cx, cy) = (self.px(x), self.py(y));
        let _ = write!(
            self.body,
            r##"<rect class="{}" x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}"/>"##,
            escape(class),
            cx - r,
            cy - r,
            2.0 * r,
            2.0 * r
        );
    }

    /// A text label beside a data point (offset in px).
    pub fn label(&mut self, x: f64, y: f64, dx: f64, dy: f64, text: &str) {
        if !self.contains(x, y) {
            return;
        }
        let _ = write!(
            self.body,
            r##"<text class="mark" x="{:.1}" y="{:.1}">{}</text>"##,
            self.px(x) + dx,
            self.py(y) + dy,
            escape(text)
        );
    }

    /// An arrow from a data point, `(dx, dy)` in px on the page (right, down).
    pub fn arrow(&mut self, x: f64, y: f64, dx: f64, dy: f64) {
        if !(self.contains(x, y) && dx.is_finite() && dy.is_finite()) {
            return;
        }
        let (x0, y0) = (self.px(x), self.py(y));
        arrow_path(&mut self.body, x0, y0, dx, dy);
    }

    /// A scale bar of `px` pixels labelled `text`, with an arrow of the same length, in the
    /// lower-right corner of the plot area.
    pub fn scale_bar(&mut self, px: f64, text: &str) {
        if !(px.is_finite() && px > 0.0) {
            return;
        }
        let x1 = self.width - self.right - 12.0;
        let x0 = x1 - px;
        let y = self.height - self.bottom - 14.0;
        let _ = write!(
            self.body,
            r##"<rect class="legend-bg" x="{:.1}" y="{:.1}" width="{:.1}" height="34"/>"##,
            x0 - 8.0,
            y - 22.0,
            px + 16.0
        );
        arrow_path(&mut self.body, x0, y, px, 0.0);
        let _ = write!(
            self.body,
            r##"<text class="scale" x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            0.5 * (x0 + x1),
            y - 8.0,
            escape(text)
        );
    }

    /// Raw SVG appended to the plot (the caller escapes any text in it).
    pub fn raw(&mut self, svg: &str) {
        self.body.push_str(svg);
    }

    /// The `<svg>` element.
    pub fn finish(self, aria_label: &str) -> String {
        format!(
            r##"<svg xmlns="http://www.w3.org/2000/svg" class="plot" role="img" aria-label="{}" viewBox="0 0 {:.0} {:.0}" width="{:.0}" height="{:.0}">{}</svg>"##,
            escape(aria_label),
            self.width,
            self.height,
            self.width,
            self.height,
            self.body
        )
    }
}

/// A line with an arrow head from `(x0, y0)` by `(dx, dy)` px.
fn arrow_path(out: &mut String, x0: f64, y0: f64, dx: f64, dy: f64) {
    let len = dx.hypot(dy);
    let (x1, y1) = (x0 + dx, y0 + dy);
    let _ = write!(
        out,
        r##"<line class="arrow" x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{COLOUR_ARROW}" stroke-width="1.6"/>"##
    );
    if len < 1.0 {
        return;
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = 7.0f64.min(0.5 * len.max(4.0));
    let (bx, by) = (x1 - head * ux, y1 - head * uy);
    let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
    let _ = write!(
        out,
        r##"<path class="arrow-head" d="M{x1:.1} {y1:.1}L{:.1} {:.1}L{:.1} {:.1}Z" fill="{COLOUR_ARROW}"/>"##,
        bx + nx,
        by + ny,
        bx - nx,
        by - ny
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(
            nice_ticks(0.0, 10.0, 5),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        let t = nice_ticks(-3.3, 47.0, 6);
        assert_eq!(t.first(), Some(&0.0));
        assert!(t.iter().all(|v| (-3.3..=47.0).contains(v)));
        assert!(nice_ticks(1.0, 1.0, 5).is_empty());
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
        assert_eq!(nice_floor(37.0), 20.0);
        assert_eq!(nice_floor(5.0), 5.0);
        assert_eq!(nice_step(0.3), 0.5);
    }

    #[test]
    fn ranges_pad_and_clamp() {
        let r = Range::of([1.0, 3.0, f64::NAN], 0.5, 0.0);
        assert_eq!((r.lo, r.hi), (0.0, 4.0));
        let r = Range::of([5.0], 0.1, 2.0);
        assert_eq!((r.lo, r.hi), (4.0, 6.0));
        let r = Range { lo: -5.0, hi: 20.0 }.clamped(0.0, 180.0);
        assert_eq!((r.lo, r.hi), (0.0, 25.0));
    }

    #[test]
    fn markers_outside_the_area_and_text_are_safe() {
        let mut p = Plot::new(
            "a <b>",
            300.0,
            200.0,
            Range { lo: 0.0, hi: 1.0 },
            Range { lo: 0.0, hi: 1.0 },
            false,
        );
        p.circle(2.0, 0.5, 4.0, COLOUR_USED, false, "t");
        p.circle(f64::NAN, 0.5, 4.0, COLOUR_USED, false, "t");
        p.label(0.5, 0.5, 0.0, 0.0, "T&1 <x>");
        p.axes("x", "y");
        let svg = p.finish("plot");
        assert!(!svg.contains("<circle"));
        assert!(svg.contains("T&amp;1 &lt;x&gt;") && svg.contains("a &lt;b&gt;"));
        assert!(!svg.contains("NaN"));
    }
}
