//! The contact loop with AVX-512F: as [`super::avx2`], eight candidates at a time, with
//! compressing stores.

use super::cell_list::{PAD, lane};
use super::scene::{self, BlockScratch, Candidates, Hits, Scene};
use std::arch::x86_64::*;

/// [`scene::block`] with [`gather_avx512`] and [`hits_avx512`].
///
/// # Panics
/// If the processor lacks AVX-512F.
pub(super) fn block(
    s: &Scene,
    own: std::ops::Range<usize>,
    reach: (usize, usize),
    sc: &mut BlockScratch,
) -> usize {
    assert!(
        is_x86_feature_detected!("avx512f"),
        "the processor lacks AVX-512F"
    );
    // SAFETY: the processor has AVX-512F, checked just above.
    unsafe { block_avx512(s, own, reach, sc) }
}

#[target_feature(enable = "avx512f")]
fn block_avx512(
    s: &Scene,
    own: std::ops::Range<usize>,
    reach: (usize, usize),
    sc: &mut BlockScratch,
) -> usize {
    // The closures inherit AVX-512F from this function.
    scene::block(
        s,
        own,
        reach,
        sc,
        |s, cols, c| gather_avx512(s, cols, c),
        |s, r0, excl, c, hits| hits_avx512(s, r0, excl, c, hits),
    )
}

/// `gather` for [`scene::block`], eight places at a time (the copies of a range's last
/// group run past its end, onto entries that the next range or the scan's mask discards).
#[target_feature(enable = "avx512f")]
#[inline]
fn gather_avx512(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
    let places: usize = cols.iter().map(|(lo, hi)| hi - lo).sum();
    assert!(c.place.len() >= places + PAD && c.lanes.iter().all(|l| l.len() >= places + PAD));
    let offsets = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
    let mut m = 0;
    for (lo, hi) in cols {
        // The places end at most at the vertex count n, and the lanes and `sorted` have
        // n + PAD entries (asserted in `Scene::new`): the reads stay in bounds.
        debug_assert!(s.lanes.iter().all(|l| hi + PAD <= l.len()) && hi + PAD <= s.sorted.len());
        let mut p = lo;
        while p < hi {
            let at = m + (p - lo);
            // SAFETY: p + 8 <= hi + PAD for the reads (see above); at + 8 <= places + PAD
            // for the writes (asserted above).
            unsafe {
                for (to, from) in c.lanes.iter_mut().zip(&s.lanes) {
                    let v = _mm512_loadu_pd(from.as_ptr().add(p));
                    _mm512_storeu_pd(to.as_mut_ptr().add(at), v);
                }
                let vs = _mm256_loadu_si256(s.sorted.as_ptr().add(p).cast());
                _mm256_storeu_si256(c.vertex.as_mut_ptr().add(at).cast(), vs);
                let ps = _mm512_add_epi64(_mm512_set1_epi64(p as i64), offsets);
                _mm512_storeu_si512(c.place.as_mut_ptr().add(at).cast(), ps);
            }
            p += 8;
        }
        m += hi - lo;
    }
    c.len = m;
}

/// `find` for [`scene::block`], with the same arithmetic as [`scene::scalar_hits`] eight
/// lanes at a time (lanes beyond the run are masked off).
#[target_feature(enable = "avx512f")]
#[inline]
fn hits_avx512(
    s: &Scene,
    r0: (f64, f64),
    excl: [u32; 3],
    c: &Candidates,
    hits: &mut Hits,
) -> usize {
    let l = &c.lanes;
    assert!(hits.place.len() >= c.len + PAD);
    assert!(c.place.len() >= c.len + PAD && l.iter().all(|l| l.len() >= c.len + PAD));
    let (x0, y0) = (_mm512_set1_pd(r0.0), _mm512_set1_pd(r0.1));
    let (reach2, drmax2) = (_mm512_set1_pd(s.reach2), _mm512_set1_pd(s.drmax2));
    let (zero, one) = (_mm512_setzero_pd(), _mm512_set1_pd(1.0));
    let ex = excl.map(|e| _mm512_set1_epi64(e as i64));
    let mut nh = 0;
    let mut i = 0;
    while i < c.len {
        let valid: __mmask8 = if c.len - i >= 8 {
            0xff
        } else {
            (1 << (c.len - i)) - 1
        };
        // SAFETY: i + 8 <= c.len + PAD <= every lane's length (asserted above).
        let load = |k: usize| unsafe { _mm512_loadu_pd(l[k].as_ptr().add(i)) };
        let wx = _mm512_sub_pd(x0, load(lane::X));
        let wy = _mm512_sub_pd(y0, load(lane::Y));
        let dr2 = _mm512_add_pd(_mm512_mul_pd(wx, wx), _mm512_mul_pd(wy, wy));
        let near = _mm512_mask_cmp_pd_mask::<_CMP_NGT_UQ>(valid, dr2, reach2);
        // SAFETY: as for the lanes.
        let vs = unsafe { _mm256_loadu_si256(c.vertex.as_ptr().add(i).cast()) };
        let vs = _mm512_cvtepu32_epi64(vs);
        let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[0]);
        let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[1]);
        let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[2]);
        // Both edges: xi = (w . e) (1 / |e|^2), xt = clamp(xi, 0, 1), dr = w - xt e.
        let edge = |ekx: usize, eky: usize, ekk: usize| {
            let (ex, ey) = (load(ekx), load(eky));
            let dot = _mm512_add_pd(_mm512_mul_pd(wx, ex), _mm512_mul_pd(wy, ey));
            let xi = _mm512_mul_pd(dot, load(ekk));
            // max(0, xi) is 0 if 0 > xi, else xi (also if xi is NaN); likewise min:
            // exactly f64::clamp.
            let xt = _mm512_min_pd(one, _mm512_max_pd(zero, xi));
            let dx = _mm512_sub_pd(wx, _mm512_mul_pd(xt, ex));
            let dy = _mm512_sub_pd(wy, _mm512_mul_pd(xt, ey));
            let d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
            (xi, xt, dx, dy, d2)
        };
        let a = edge(lane::EAX, lane::EAY, lane::EAA);
        let b = edge(lane::EBX, lane::EBY, lane::EBB);
        let pick_b = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a.4, b.4);
        let xi = _mm512_mask_blend_pd(pick_b, a.0, b.0);
        let xt = _mm512_mask_blend_pd(pick_b, a.1, b.1);
        let dx = _mm512_mask_blend_pd(pick_b, a.2, b.2);
        let dy = _mm512_mask_blend_pd(pick_b, a.3, b.3);
        let d2 = _mm512_mask_blend_pd(pick_b, a.4, b.4);
        // Not (xi > 1 or d2 >= drmax^2).
        let keep = _mm512_mask_cmp_pd_mask::<_CMP_NGT_UQ>(near, xi, one);
        let keep = _mm512_mask_cmp_pd_mask::<_CMP_NGE_UQ>(keep, d2, drmax2);
        // SAFETY: as for the lanes.
        let places = unsafe { _mm512_loadu_si512(c.place.as_ptr().add(i).cast()) };
        let picks = _mm512_maskz_mov_epi64(pick_b, _mm512_set1_epi64(-1));
        // SAFETY: every lane of `hits` has room for nh + 8 values (asserted above, and
        // nh counts kept candidates only); the stores are unaligned.
        unsafe {
            let at = |v: &mut Vec<f64>| v.as_mut_ptr().add(nh);
            let pack = |v| _mm512_maskz_compress_pd(keep, v);
            _mm512_storeu_pd(at(&mut hits.xt), pack(xt));
            _mm512_storeu_pd(at(&mut hits.drx), pack(dx));
            _mm512_storeu_pd(at(&mut hits.dry), pack(dy));
            _mm512_storeu_pd(at(&mut hits.d2), pack(d2));
            let place = hits.place.as_mut_ptr().add(nh).cast();
            _mm512_storeu_si512(place, _mm512_maskz_compress_epi64(keep, places));
            let pick = hits.pick_b.as_mut_ptr().add(nh).cast();
            _mm512_storeu_si512(pick, _mm512_maskz_compress_epi64(keep, picks));
        }
        nh += keep.count_ones() as usize;
        i += 8;
    }
    nh
}
