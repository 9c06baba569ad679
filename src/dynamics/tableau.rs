//! The coefficients of the Rosenbrock method, in the form
//!
//! ```text
//! G = I / (h gamma) - J(t0, y0)
//! Y_i = y0 + sum_{j<i} a_ij K_j                  (a new f only where `new_f[i]`)
//! G K_i = f(t0 + alpha_i h, Y_i) + sum_{j<i} (c_ij / h) K_j + h gamma_i df/dt(t0, y0)
//! y1 = y0 + sum_j m_j K_j,   error estimate sum_j e_j K_j
//! ```
//!
//! (Hairer & Wanner, Solving Ordinary Differential Equations II, 2nd ed., sec. IV.7, in the
//! transformed variables K_i = h gamma sum_j gamma_ij k_j that avoid a matrix product per
//! stage.) The numbers are RODAS4's, as published there.

pub struct Tableau {
    pub stages: usize,
    pub gamma: f64,
    /// Strictly lower triangular, row by row: a[i][j] for j < i.
    pub a: &'static [&'static [f64]],
    pub c: &'static [&'static [f64]],
    pub alpha: &'static [f64],
    /// gamma_i = sum_j gamma_ij, the weight of df/dt in stage i.
    pub gamma_i: &'static [f64],
    pub m: &'static [f64],
    pub e: &'static [f64],
    /// Whether stage i evaluates f anew (false: it reuses the previous stage's value).
    pub new_f: &'static [bool],
}

const A51: f64 = 1.221_224_509_226_641;
const A52: f64 = 6.019_134_481_288_629;
const A53: f64 = 12.537_083_329_320_87;
const A54: f64 = -0.687_886_036_105_895;

pub const RODAS4: Tableau = Tableau {
    stages: 6,
    gamma: 0.25,
    a: &[
        &[],
        &[1.544],
        &[0.946_678_528_081_582_6, 0.255_701_169_898_328_4],
        &[
            3.314_825_187_068_521,
            2.896_124_015_972_201,
            0.998_641_913_997_781_7,
        ],
        &[A51, A52, A53, A54],
        &[A51, A52, A53, A54, 1.0],
    ],
    c: &[
        &[],
        &[-5.6688],
        &[-2.430_093_356_833_875, -0.206_359_915_709_191_5],
        &[
            -0.107_352_905_815_137_5,
            -9.594_562_251_023_355,
            -20.470_286_148_096_16,
        ],
        &[
            7.496_443_313_967_647,
            -10.246_804_314_643_52,
            -33.999_903_528_199_05,
            11.708_908_932_061_6,
        ],
        &[
            8.083_246_795_921_522,
            -7.981_132_988_064_893,
            -31.521_594_328_743_71,
            16.319_305_431_231_36,
            -6.058_818_238_834_054,
        ],
    ],
    alpha: &[0.0, 0.386, 0.21, 0.63, 1.0, 1.0],
    gamma_i: &[0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23, 0.0, 0.0],
    m: &[A51, A52, A53, A54, 1.0, 1.0],
    e: &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    new_f: &[true; 6],
};
