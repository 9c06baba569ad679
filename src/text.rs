//! How numbers, counts and colours are written in messages and reports: one definition for
//! the checker, the stability numbers, the reports and the pictures.

/// A number as a person would write it: the fewest significant digits that give it back to
/// within rounding noise (a relative 1e-12), so that 1000.2500000000001 shows as 1000.25 and
/// 3 x 0.3 as 0.9; in exponent form (1e200, 2.5e-7) outside 1e-5 .. 1e9, where the plain
/// form would be a long run of zeros.
pub fn short(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let plain = (1e-5..1e9).contains(&x.abs());
    for d in 1..17 {
        let r: f64 = format!("{x:.*e}", d - 1).parse().unwrap_or(x);
        if (r - x).abs() <= 1e-12 * x.abs() {
            return if plain {
                format!("{r}")
            } else {
                format!("{r:e}")
            };
        }
    }
    if plain {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Three significant digits, trailing zeros dropped.
pub fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if !(-4..6).contains(&mag) {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{e}", trim(m.to_string()));
    }
    let decimals = (2 - mag).max(0) as usize;
    trim(format!("{v:.decimals$}"))
}

/// `x` rounded to `d` significant digits.
pub fn digits(x: f64, d: usize) -> String {
    if !x.is_finite() || d == 0 {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.*e}", d - 1).parse().unwrap_or(x);
    format!("{rounded}")
}

/// `n` and the noun, in the singular for 1: "1 frame", "3 frames".
pub fn plural(n: impl std::fmt::Display, noun: &str) -> String {
    let text = n.to_string();
    if text == "1" {
        format!("1 {noun}")
    } else {
        format!("{text} {noun}s")
    }
}

/// A colour written `#rrggbb` or `#rgb` (hex digits, either case).
pub fn parse_colour(text: &str) -> Option<[u8; 3]> {
    let hex = text.strip_prefix('#')?;
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let digit = |i: usize| u8::from_str_radix(&hex[i..i + 1], 16).ok();
    match hex.len() {
        6 => {
            let byte = |i: usize| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok();
            Some([byte(0)?, byte(1)?, byte(2)?])
        }
        3 => Some([digit(0)? * 17, digit(1)? * 17, digit(2)? * 17]),
        _ => None,
    }
}

/// A colour as `#rrggbb`, lower case: what [`parse_colour`] reads.
pub fn colour_hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}
