//! The contact loop with AVX2: the candidates copied and scanned four at a time.

use super::cell_list::{PAD, lane};
use super::scene::{self, BlockScratch, Candidates, Hits, Scene};
use std::arch::x86_64::*;

/// [`scene::block`] with [`gather_avx2`] and [`hits_avx2`].
///
/// # Panics
/// If the processor lacks AVX2.
pub(super) fn block(
    s: &Scene,
    own: std::ops::Range<usize>,
    reach: (usize, usize),
    sc: &mut BlockScratch,
) -> usize {
    assert!(is_x86_feature_detected!("avx2"), "the processor lacks AVX2");
    // SAFETY: the processor has AVX2, checked just above.
    unsafe { block_avx2(s, own, reach, sc) }
}

#[target_feature(enable = "avx2")]
fn block_avx2(
    s: &Scene,
    own: std::ops::Range<usize>,
    reach: (usize, usize),
    sc: &mut BlockScratch,
) -> usize {
    // The closures inherit AVX2 from this function.
    scene::block(
        s,
        own,
        reach,
        sc,
        |s, cols, c| gather_avx2(s, cols, c),
        |s, r0, excl, c, hits| hits_avx2(s, r0, excl, c, hits),
    )
}

/// `gather` for [`scene::block`], four places at a time (the copies of a range's last
/// group run past its end, onto entries that the next range or the scan's mask discards).
#[target_feature(enable = "avx2")]
#[inline]
fn gather_avx2(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
    let places: usize = cols.iter().map(|(lo, hi)| hi - lo).sum();
    assert!(c.place.len() >= places + PAD && c.lanes.iter().all(|l| l.len() >= places + PAD));
    let offsets = _mm256_set_epi64x(3, 2, 1, 0);
    let mut m = 0;
    for (lo, hi) in cols {
        // The places end at most at the vertex count n, and the lanes and `sorted` have
        // n + PAD entries (asserted in `Scene::new`): the reads stay in bounds.
        debug_assert!(s.lanes.iter().all(|l| hi + PAD <= l.len()) && hi + PAD <= s.sorted.len());
        let mut p = lo;
        while p < hi {
            let at = m + (p - lo);
            // SAFETY: p + 4 <= hi + PAD for the reads (see above); at + 4 <= places + PAD
            // for the writes (asserted above).
            unsafe {
                for (to, from) in c.lanes.iter_mut().zip(&s.lanes) {
                    let v = _mm256_loadu_pd(from.as_ptr().add(p));
                    _mm256_storeu_pd(to.as_mut_ptr().add(at), v);
                }
                let vs = _mm_loadu_si128(s.sorted.as_ptr().add(p).cast());
                _mm_storeu_si128(c.vertex.as_mut_ptr().add(at).cast(), vs);
                let ps = _mm256_add_epi64(_mm256_set1_epi64x(p as i64), offsets);
                _mm256_storeu_si256(c.place.as_mut_ptr().add(at).cast(), ps);
            }
            p += 4;
        }
        m += hi - lo;
    }
    c.len = m;
}

/// `find` for [`scene::block`], with the same arithmetic as [`scene::scalar_hits`] four lanes at
/// a time (lanes beyond the run are computed on the spare entries and masked off).
#[target_feature(enable = "avx2")]
#[inline]
fn hits_avx2(s: &Scene, r0: (f64, f64), excl: [u32; 3], c: &Candidates, hits: &mut Hits) -> usize {
    let l = &c.lanes;
    assert!(hits.place.len() >= c.len + PAD);
    assert!(c.place.len() >= c.len + PAD && l.iter().all(|l| l.len() >= c.len + PAD));
    let (x0, y0) = (_mm256_set1_pd(r0.0), _mm256_set1_pd(r0.1));
    let (reach2, drmax2) = (_mm256_set1_pd(s.reach2), _mm256_set1_pd(s.drmax2));
    let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
    let ex = excl.map(|e| _mm_set1_epi32(e as i32));
    let mut nh = 0;
    let mut i = 0;
    while i < c.len {
        // SAFETY: i + 4 <= c.len + PAD <= every lane's length (asserted above).
        let load = |k: usize| unsafe { _mm256_loadu_pd(l[k].as_ptr().add(i)) };
        let wx = _mm256_sub_pd(x0, load(lane::X));
        let wy = _mm256_sub_pd(y0, load(lane::Y));
        let dr2 = _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy));
        let far = _mm256_cmp_pd::<_CMP_GT_OQ>(dr2, reach2);
        // SAFETY: as for the lanes.
        let vs = unsafe { _mm_loadu_si128(c.vertex.as_ptr().add(i).cast()) };
        let same = |e| _mm_cmpeq_epi32(vs, e);
        let excluded = _mm_or_si128(_mm_or_si128(same(ex[0]), same(ex[1])), same(ex[2]));
        // Widened to 64-bit lanes (all ones stay all ones).
        let excluded = _mm256_cvtepi32_epi64(excluded);
        let far = _mm256_or_pd(far, _mm256_castsi256_pd(excluded));
        let rem = c.len - i;
        let valid = if rem >= 4 { 15 } else { (1 << rem) - 1 };
        // Both edges: xi = (w . e) (1 / |e|^2), xt = clamp(xi, 0, 1), dr = w - xt e.
        let edge = |ekx: usize, eky: usize, ekk: usize| {
            let (ex, ey) = (load(ekx), load(eky));
            let dot = _mm256_add_pd(_mm256_mul_pd(wx, ex), _mm256_mul_pd(wy, ey));
            let xi = _mm256_mul_pd(dot, load(ekk));
            // max(0, xi) is 0 if 0 > xi, else xi (also if xi is NaN); likewise min:
            // exactly f64::clamp.
            let xt = _mm256_min_pd(one, _mm256_max_pd(zero, xi));
            let dx = _mm256_sub_pd(wx, _mm256_mul_pd(xt, ex));
            let dy = _mm256_sub_pd(wy, _mm256_mul_pd(xt, ey));
            let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            (xi, xt, dx, dy, d2)
        };
        let a = edge(lane::EAX, lane::EAY, lane::EAA);
        let b = edge(lane::EBX, lane::EBY, lane::EBB);
        let pick_b = _mm256_cmp_pd::<_CMP_GT_OQ>(a.4, b.4);
        let xi = _mm256_blendv_pd(a.0, b.0, pick_b);
        let xt = _mm256_blendv_pd(a.1, b.1, pick_b);
        let dx = _mm256_blendv_pd(a.2, b.2, pick_b);
        let dy = _mm256_blendv_pd(a.3, b.3, pick_b);
        let d2 = _mm256_blendv_pd(a.4, b.4, pick_b);
        let miss = _mm256_or_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(xi, one),
            _mm256_cmp_pd::<_CMP_GE_OQ>(d2, drmax2),
        );
        // SAFETY: as for the lanes.
        let places = unsafe { _mm256_loadu_si256(c.place.as_ptr().add(i).cast()) };
        let reject = _mm256_or_pd(far, miss);
        let keep = !_mm256_movemask_pd(reject) as usize & valid;
        // Compact the kept lanes to the front (each 64-bit lane is two 32-bit ones)
        // and store all four at `nh`: nh + 4 <= c.len + PAD.
        // SAFETY: `COMPACT` has 16 rows of 8 values.
        let order = unsafe { _mm256_loadu_si256(COMPACT[keep].as_ptr().cast()) };
        let pack_pd =
            |v: __m256d| _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), order));
        let pack_si = |v: __m256i| _mm256_permutevar8x32_epi32(v, order);
        // SAFETY: every lane of `hits` has room for nh + 4 values (asserted above, and
        // nh counts kept candidates only); the stores are unaligned.
        unsafe {
            let at = |v: &mut Vec<f64>| v.as_mut_ptr().add(nh);
            _mm256_storeu_pd(at(&mut hits.xt), pack_pd(xt));
            _mm256_storeu_pd(at(&mut hits.drx), pack_pd(dx));
            _mm256_storeu_pd(at(&mut hits.dry), pack_pd(dy));
            _mm256_storeu_pd(at(&mut hits.d2), pack_pd(d2));
            let place = hits.place.as_mut_ptr().add(nh).cast();
            _mm256_storeu_si256(place, pack_si(places));
            let pick = hits.pick_b.as_mut_ptr().add(nh).cast();
            _mm256_storeu_si256(pick, pack_si(_mm256_castpd_si256(pick_b)));
        }
        // The number of bits set in `keep`, four bits per value of `keep`.
        nh += (0x4332_3221_3221_2110_u64 >> (4 * keep) & 15) as usize;
        i += 4;
    }
    nh
}

/// Row `m`: the 32-bit lanes that move the 64-bit lanes set in `m` to the front, in order.
const COMPACT: [[i32; 8]; 16] = {
    let mut t = [[0; 8]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut j, mut k) = (0, 0);
        while j < 4 {
            if m >> j & 1 == 1 {
                t[m][2 * k] = 2 * j;
                t[m][2 * k + 1] = 2 * j + 1;
                k += 1;
            }
            j += 1;
        }
        m += 1;
    }
    t
};
