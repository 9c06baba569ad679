//! The colour maps (viridis for the grid field, plasma for a per-cell field) and the
//! cell-type palette.

use plotters::style::RGBColor;

const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

const PLASMA: [[u8; 3]; 11] = [
    [0x0d, 0x08, 0x87],
    [0x41, 0x04, 0x9d],
    [0x6a, 0x00, 0xa8],
    [0x8f, 0x0d, 0xa4],
    [0xb1, 0x2a, 0x90],
    [0xcc, 0x47, 0x78],
    [0xe1, 0x64, 0x62],
    [0xf2, 0x84, 0x4b],
    [0xfc, 0xa6, 0x36],
    [0xfc, 0xce, 0x25],
    [0xf0, 0xf9, 0x21],
];

/// Okabe & Ito (2008), black replaced by grey so that filled cells stay distinct from
/// their outlines.
const PALETTE: [[u8; 3]; 8] = [
    [0xe6, 0x9f, 0x00],
    [0x56, 0xb4, 0xe9],
    [0x00, 0x9e, 0x73],
    [0xf0, 0xe4, 0x42],
    [0x00, 0x72, 0xb2],
    [0xd5, 0x5e, 0x00],
    [0xcc, 0x79, 0xa7],
    [0x99, 0x99, 0x99],
];

/// Colour for values that are not finite.
const MISSING: [u8; 3] = [0x80, 0x80, 0x80];

/// Number of colours a map is quantised to (in the picture and in its colour bar).
pub const COLOURS: usize = 256;

/// A perceptual colour map, quantised to [`COLOURS`] entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColourMap {
    /// For the grid field.
    Viridis,
    /// For a per-cell field.
    Plasma,
}

impl ColourMap {
    fn stops(self) -> &'static [[u8; 3]; 11] {
        match self {
            ColourMap::Viridis => &VIRIDIS,
            ColourMap::Plasma => &PLASMA,
        }
    }

    /// The colour of `t` in [0, 1] (clamped; grey for NaN), as the picture shows it: the
    /// entry of the [`COLOURS`]-entry table that `t` falls in.
    pub fn colour(self, t: f64) -> [u8; 3] {
        if t.is_nan() {
            return MISSING;
        }
        let k = ((t.clamp(0.0, 1.0) * COLOURS as f64) as usize).min(COLOURS - 1);
        self.entry(k)
    }

    /// Entry `k` of the table: the map at the middle (k + 1/2) / COLOURS of the bin, except
    /// that the first and last entries are the map's ends.
    pub fn entry(self, k: usize) -> [u8; 3] {
        let t = if k == 0 {
            0.0
        } else if k >= COLOURS - 1 {
            1.0
        } else {
            (k as f64 + 0.5) / COLOURS as f64
        };
        let s = self.stops();
        let u = t * (s.len() - 1) as f64;
        let i = (u.floor() as usize).min(s.len() - 2);
        let f = u - i as f64;
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
        [
            mix(s[i][0], s[i + 1][0]),
            mix(s[i][1], s[i + 1][1]),
            mix(s[i][2], s[i + 1][2]),
        ]
    }
}

/// The palette colour of cell type `k` (the palette repeats after eight types).
pub fn type_colour(k: i64) -> [u8; 3] {
    PALETTE[k.rem_euclid(PALETTE.len() as i64) as usize]
}

/// The colour of cell type `k`: the one the model chose for it, else the palette's.
pub fn cell_type_colour(k: i64, chosen: &[Option<[u8; 3]>]) -> [u8; 3] {
    usize::try_from(k)
        .ok()
        .and_then(|i| chosen.get(i).copied().flatten())
        .unwrap_or_else(|| type_colour(k))
}

/// The dark and the light halo an outline is drawn over: black and white, so that every
/// colour has a contrast of at least 4.58 with one of them (the WCAG's 4.5 for text; a grey
/// of 20 and one of 240 would leave mid-tones such as #1f77b4 at 4.2).
pub const DARK_HALO: [u8; 3] = [0, 0, 0];
pub const LIGHT_HALO: [u8; 3] = [255, 255, 255];

/// Relative luminance (WCAG 2), 0 for black to 1 for white.
pub fn luminance(c: [u8; 3]) -> f64 {
    let lin = |v: u8| {
        let s = f64::from(v) / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
}

/// WCAG 2 contrast ratio of two colours, 1 (the same) to 21 (black on white).
pub fn contrast(a: [u8; 3], b: [u8; 3]) -> f64 {
    let (la, lb) = (luminance(a), luminance(b));
    (la.max(lb) + 0.05) / (la.min(lb) + 0.05)
}

/// The halo an outline of colour `c` is drawn over: dark or light, whichever contrasts more
/// with it, so that the outline stands out from any heat-map colour beneath (a white or yellow
/// type gets the dark halo, a navy one the light).
pub fn halo_for(c: [u8; 3]) -> [u8; 3] {
    if contrast(c, DARK_HALO) >= contrast(c, LIGHT_HALO) {
        DARK_HALO
    } else {
        LIGHT_HALO
    }
}

pub(super) fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}
