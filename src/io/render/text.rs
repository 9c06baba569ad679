//! The words and numbers on a picture: the built-in font, axis ticks and their labels, the
//! colour bars' end values, the title.

use std::sync::OnceLock;

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::style::{FontStyle, register_font as register_plotters_font};

use super::options::RenderError;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
pub(super) const FONT: &str = "sans-serif";

pub(super) fn register_font() -> Result<(), RenderError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok =
        *DONE.get_or_init(|| register_plotters_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(RenderError::Invalid(
            "the built-in font could not be loaded".into(),
        ))
    }
}

/// The key points plotters puts on an axis of `lo..hi` with at most `n` labels.
/// More if that gives fewer than two: an axis needs two labels to be read.
/// Returns the points and the label count that gives them.
pub(super) fn ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    let r: RangedCoordf64 = (lo..hi).into();
    let mut k = r.key_points(n);
    let mut n = n;
    while k.len() < 2 && n < 24 {
        n += 1;
        k = r.key_points(n);
    }
    (k, n)
}

/// How an axis or a colour bar writes its tick values: with `decimals` digits after the
/// point, in units of 10^`exp` (which the axis's name then says, as matplotlib does with
/// its offset text) when the values are very large or very small.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TickFormat {
    decimals: usize,
    exp: i32,
}

/// `n` in superscript digits, with a real minus sign.
fn superscript(n: i32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().bytes() {
        s.push(D[(c - b'0') as usize]);
    }
    s
}

impl TickFormat {
    pub(super) fn new(ticks: &[f64], lo: f64, hi: f64) -> TickFormat {
        let step = ticks
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let step = if step.is_finite() && step > 0.0 {
            step
        } else {
            (hi - lo).abs().max(1e-300)
        };
        let mag = ticks
            .iter()
            .fold(lo.abs().max(hi.abs()), |m, t| m.max(t.abs()));
        let exp = if mag >= 1e5 || (mag < 1e-3 && mag > 0.0) {
            mag.log10().floor() as i32
        } else {
            0
        };
        let rel = step / 10f64.powi(exp);
        let mut decimals = 0;
        while decimals < 10 {
            let scaled = rel * 10f64.powi(decimals as i32);
            if (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0) {
                break;
            }
            decimals += 1;
        }
        TickFormat { decimals, exp }
    }

    pub(super) fn fmt(&self, v: f64) -> String {
        let s = format!("{:.*}", self.decimals, v / 10f64.powi(self.exp));
        // -0.0 and values that round to it.
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            "0".to_string()
        } else {
            s.replace('-', "\u{2212}")
        }
    }

    /// `name`, with the unit of the ticks when they are scaled: "x (×10⁻⁴)".
    pub(super) fn label(&self, name: &str) -> String {
        if self.exp == 0 {
            name.to_string()
        } else {
            format!("{name} (×10{})", superscript(self.exp))
        }
    }
}

/// A time for the stamp: at most six significant digits, no trailing zeros.
pub fn format_time(t: f64) -> String {
    if t == 0.0 || !t.is_finite() {
        return format!("{}", if t == 0.0 { 0.0 } else { t });
    }
    let mag = t.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        let s = format!("{t:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        let e: i32 = e.parse().unwrap_or(0);
        return format!("{}×10{}", m.replace('-', "\u{2212}"), superscript(e));
    }
    let decimals = (5 - mag).max(0) as usize;
    let s = format!("{t:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    s.replace('-', "\u{2212}")
}

/// A picture's title: the model's name, the grid field, the per-cell field that colours the
/// cells, and the time, e.g. `french_flag: m, t = 3` or `cell_sorting: cells by area, t = 4`.
pub fn title(model: Option<&str>, field: Option<&str>, cells_by: Option<&str>, t: f64) -> String {
    let mut what: Vec<String> = Vec::new();
    what.extend(field.map(str::to_string));
    what.extend(cells_by.map(|n| format!("cells by {n}")));
    what.push(format!("t = {}", format_time(t)));
    let what = what.join(", ");
    match model {
        Some(m) if !m.is_empty() => format!("{m}: {what}"),
        _ => what,
    }
}

/// A colour bar's end value: three significant digits in the ticks' unit, so that the ends
/// of a range such as 0.0137 .. 2.87 read as themselves, not as the nearest tick.
pub(super) fn end_label(f: &TickFormat, v: f64) -> String {
    let scaled = v / 10f64.powi(f.exp);
    let s = if scaled == 0.0 || !scaled.is_finite() {
        "0".to_string()
    } else {
        let mag = scaled.abs().log10().floor() as i32;
        let decimals = ((2 - mag).max(0) as usize).max(f.decimals);
        let s = format!("{scaled:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".to_string()
    } else {
        s.replace('-', "\u{2212}")
    }
}
