//! `Lanes<N>`: N independent f32 values that move through the scattering
//! code together, so that one copy of the arithmetic serves a single vertex
//! (`N = 1`) and a SIMD batch (`N = 32`, several vector registers). Every
//! operation is a plain per-lane loop without calls, which LLVM turns into
//! vector instructions; `exp` and `ln` are polynomial so that they
//! vectorise too.
//!
//! The code is generic over an [`Instructions`], the instruction set it is
//! compiled for: that rounds `a * b + c` once where the set has a fused
//! multiply-add, and chooses the hand-written AVX2 kernels of
//! [`Lanes::pick`] and [`store_rows`] where it has AVX2.
//!
//! Arrays are filled by [`each`], a plain indexed loop: `std::array::from_fn`
//! goes through an iterator adaptor that LLVM leaves as an out-of-line call
//! per lane, which keeps the batch from vectorising at all.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::instructions::Instructions;

/// `[f(0), f(1), ..., f(N - 1)]`, written so that it always inlines.
#[inline(always)]
pub fn each<T: Copy + Default, const N: usize>(f: impl Fn(usize) -> T) -> [T; N] {
    let mut out = [T::default(); N];
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = f(i);
    }
    out
}

/// N f32 lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<const N: usize>(pub [f32; N]);

/// A per-lane condition.
pub type Mask<const N: usize> = [bool; N];

/// Whether any lane of `mask` is set. A plain loop: `contains` and
/// `Iterator::any` stay out-of-line calls that scan a byte at a time.
#[inline(always)]
pub fn any<const N: usize>(mask: &Mask<N>) -> bool {
    let mut set = false;
    for &lane in mask {
        set |= lane;
    }
    set
}

/// Whether every lane of `mask` is set; see [`any`].
#[inline(always)]
pub fn all<const N: usize>(mask: &Mask<N>) -> bool {
    let mut set = true;
    for &lane in mask {
        set &= lane;
    }
    set
}

impl<const N: usize> Lanes<N> {
    #[inline(always)]
    pub fn splat(x: f32) -> Self {
        Self([x; N])
    }

    #[inline(always)]
    pub fn map(self, f: impl Fn(f32) -> f32) -> Self {
        Self(each(|i| f(self.0[i])))
    }

    #[inline(always)]
    pub fn zip(self, other: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        Self(each(|i| f(self.0[i], other.0[i])))
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f32::sqrt)
    }

    #[inline(always)]
    pub fn min(self, other: Self) -> Self {
        self.zip(other, |a, b| if a < b { a } else { b })
    }

    #[inline(always)]
    pub fn max(self, other: Self) -> Self {
        self.zip(other, |a, b| if a > b { a } else { b })
    }

    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> Self {
        self.max(Self::splat(lo)).min(Self::splat(hi))
    }

    /// Rounds toward minus infinity, exactly for |x| < 2^22; NaN stays NaN.
    #[inline(always)]
    pub fn floor(self) -> Self {
        self.map(floor)
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f32::abs)
    }

    #[inline(always)]
    pub fn exp<S: Instructions>(self) -> Self {
        self.map(exp::<S>)
    }

    #[inline(always)]
    pub fn ln<S: Instructions>(self) -> Self {
        self.map(ln::<S>)
    }

    #[inline(always)]
    pub fn lt(self, other: Self) -> Mask<N> {
        each(|i| self.0[i] < other.0[i])
    }

    #[inline(always)]
    pub fn le(self, other: Self) -> Mask<N> {
        each(|i| self.0[i] <= other.0[i])
    }

    /// `a` where the mask is set, else `b`.
    #[inline(always)]
    pub fn select(mask: Mask<N>, a: Self, b: Self) -> Self {
        Self(each(|i| if mask[i] { a.0[i] } else { b.0[i] }))
    }

    /// `table[index]` in every lane, for whole-number indices, clamped to
    /// [0, 15]. With AVX2, eight lanes at a time from two in-register
    /// permutes: a load a lane, as in a gather, costs several times more.
    #[inline(always)]
    pub fn pick<S: Instructions>(table: &[f32; 16], index: Self) -> Self {
        let index = index.clamp(0.0, 15.0);
        #[cfg(target_arch = "x86_64")]
        if S::AVX2 && N.is_multiple_of(8) {
            let mut out = Self::splat(0.0);
            for (out, index) in out
                .0
                .as_chunks_mut::<8>()
                .0
                .iter_mut()
                .zip(index.0.as_chunks::<8>().0)
            {
                // SAFETY: code for a set with AVX2 runs only where the
                // CPU has it (see `Instructions`).
                *out = unsafe { pick8_avx2(table, index) };
            }
            return out;
        }
        // SAFETY: the index is a whole number in [0, 15] (above), which
        // converts exactly.
        Self(each(|i| {
            table[unsafe { index.0[i].to_int_unchecked::<u32>() } as usize]
        }))
    }
}

/// Writes lane i of C channels (at least eight) as `rows[i]`, for every row
/// (at most N).
///
/// With AVX2 (of which this needs only AVX), eight rows at a time: their
/// first eight channels by an 8x8 transpose in registers and one store a
/// row, instead of a load and a store a value.
#[inline(always)]
pub fn store_rows<S: Instructions, const N: usize, const C: usize>(
    channels: &[Lanes<N>; C],
    rows: &mut [[f32; C]],
) {
    const { assert!(C >= 8, "the transpose fills eight channels a row") };
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if S::AVX2 {
        let (groups, _) = rows.as_chunks_mut::<8>();
        for (group, rows) in groups.iter_mut().enumerate() {
            // SAFETY: code for a set with AVX2, and so AVX, runs only where
            // the CPU has it (see `Instructions`), and the group's lanes
            // are among the first `rows.len()`, at most N.
            unsafe { store8_avx(channels, group * 8, rows) };
        }
        done = groups.len() * 8;
    }
    for (l, row) in rows.iter_mut().enumerate().skip(done) {
        *row = channels.map(|channel| channel.0[l]);
    }
}

/// [`store_rows`] for the eight lanes from `first`.
///
/// # Safety
/// The CPU has AVX, and `first + 8` is at most N.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn store8_avx<const N: usize, const C: usize>(
    channels: &[Lanes<N>; C],
    first: usize,
    rows: &mut [[f32; C]; 8],
) {
    use std::arch::x86_64::*;
    // SAFETY: the caller keeps every read inside the channels' lanes.
    let r = |c: usize| unsafe { _mm256_loadu_ps(channels[c].0.as_ptr().add(first)) };
    // Pairs of channels interleaved, then quarters of four channels: in
    // `quarters[h][q]`, channels 4h to 4h + 3 of lane q in the low half
    // and of lane q + 4 in the high half.
    let low = [0, 2, 4, 6].map(|c| _mm256_unpacklo_ps(r(c), r(c + 1)));
    let high = [0, 2, 4, 6].map(|c| _mm256_unpackhi_ps(r(c), r(c + 1)));
    let quarters = [0, 2].map(|p| {
        [
            _mm256_shuffle_ps::<0x44>(low[p], low[p + 1]),
            _mm256_shuffle_ps::<0xee>(low[p], low[p + 1]),
            _mm256_shuffle_ps::<0x44>(high[p], high[p + 1]),
            _mm256_shuffle_ps::<0xee>(high[p], high[p + 1]),
        ]
    });
    for (i, row) in rows.iter_mut().enumerate() {
        let (front, back) = (quarters[0][i % 4], quarters[1][i % 4]);
        let lane = if i < 4 {
            _mm256_permute2f128_ps::<0x20>(front, back)
        } else {
            _mm256_permute2f128_ps::<0x31>(front, back)
        };
        // SAFETY: a row holds at least eight f32 (`store_rows`), of which
        // this writes the first eight.
        unsafe { _mm256_storeu_ps(row.as_mut_ptr(), lane) };
        for (value, channel) in row.iter_mut().zip(channels).skip(8) {
            *value = channel.0[first + i];
        }
    }
}

/// [`Lanes::pick`] for eight lanes whose indices are whole numbers in [0, 15].
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn pick8_avx2(table: &[f32; 16], index: &[f32; 8]) -> [f32; 8] {
    use std::arch::x86_64::*;
    let mut out = [0.0f32; 8];
    // SAFETY: every pointer covers eight f32 of its array.
    unsafe {
        let index = _mm256_cvttps_epi32(_mm256_loadu_ps(index.as_ptr()));
        // The permutes read the low three bits of each index; bit 3, moved
        // to the sign, chooses the half.
        let low = _mm256_permutevar8x32_ps(_mm256_loadu_ps(table.as_ptr()), index);
        let high = _mm256_permutevar8x32_ps(_mm256_loadu_ps(table.as_ptr().add(8)), index);
        let upper = _mm256_castsi256_ps(_mm256_slli_epi32::<28>(index));
        _mm256_storeu_ps(out.as_mut_ptr(), _mm256_blendv_ps(low, high, upper));
    }
    out
}

impl<const N: usize> Default for Lanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Self::splat(0.0)
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                self.zip(rhs, |a, b| a $op b)
            }
        }
        impl<const N: usize> $trait<f32> for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: f32) -> Self {
                self.map(|a| a $op rhs)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

/// Three lanes-wide vectors: positions, directions or RGB.
#[derive(Clone, Copy, Debug)]
pub struct Lanes3<const N: usize> {
    pub x: Lanes<N>,
    pub y: Lanes<N>,
    pub z: Lanes<N>,
}

impl<const N: usize> Lanes3<N> {
    #[inline(always)]
    pub fn splat(v: glam::Vec3) -> Self {
        Self {
            x: Lanes::splat(v.x),
            y: Lanes::splat(v.y),
            z: Lanes::splat(v.z),
        }
    }

    #[inline(always)]
    pub fn from_vec3s(v: &[glam::Vec3; N]) -> Self {
        Self {
            x: Lanes(each(|i| v[i].x)),
            y: Lanes(each(|i| v[i].y)),
            z: Lanes(each(|i| v[i].z)),
        }
    }

    #[inline(always)]
    pub fn lane(&self, i: usize) -> glam::Vec3 {
        glam::Vec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }

    #[inline(always)]
    pub fn dot(self, o: Self) -> Lanes<N> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    pub fn scale(self, s: Lanes<N>) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// Each component times the same component of `v`.
    #[inline(always)]
    pub fn times(self, v: glam::Vec3) -> Self {
        Self {
            x: self.x * v.x,
            y: self.y * v.y,
            z: self.z * v.z,
        }
    }

    /// `a` where the mask is set, else `b`.
    #[inline(always)]
    pub fn select(mask: Mask<N>, a: Self, b: Self) -> Self {
        Self {
            x: Lanes::select(mask, a.x, b.x),
            y: Lanes::select(mask, a.y, b.y),
            z: Lanes::select(mask, a.z, b.z),
        }
    }

    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    /// e^-v per component: the transmittance of an optical depth. A method
    /// rather than a closure passed to a map, which LLVM would leave as an
    /// out-of-line call for the three components.
    #[inline(always)]
    pub fn exp_neg<S: Instructions>(self) -> Self {
        Self {
            x: (-self.x).exp::<S>(),
            y: (-self.y).exp::<S>(),
            z: (-self.z).exp::<S>(),
        }
    }
}

/// `value`, or `instead` where `condition` holds, by masking bits. Written
/// as an `if`, LLVM moves the polynomial that computes `value` into a branch
/// of its own and runs it lane by lane, which undoes the vectorisation.
#[inline(always)]
fn unless(condition: bool, value: f32, instead: f32) -> f32 {
    let mask = 0u32.wrapping_sub(condition as u32);
    f32::from_bits((value.to_bits() & !mask) | (instead.to_bits() & mask))
}

/// Rounds toward minus infinity, exactly for |x| < 2^22; NaN stays NaN.
///
/// Adding and removing 1.5 * 2^23 rounds to the nearest integer in plain
/// float arithmetic. `f32::floor` is a libm call on x86-64 without SSE4.1,
/// and a float-to-integer `as` cast saturates with per-lane branches:
/// neither vectorises.
#[inline(always)]
pub fn floor(x: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0;
    let nearest = (x + ROUND) - ROUND;
    if nearest > x { nearest - 1.0 } else { nearest }
}

/// e^x for f32, within 2 ulp over the whole range; 0 below -87.3, where
/// f32 would go denormal.
#[inline(always)]
pub fn exp<S: Instructions>(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split so that n * LN2_HI is exact for the n that occur.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Adding 1.5 * 2^23 rounds to a whole number, and leaves it in the low
    // bits of the mantissa (see `floor`).
    const ROUND: f32 = 12_582_912.0;
    let xc = x.clamp(-87.3, 88.0);
    let shifted = S::mul_add(xc, LOG2_E, ROUND);
    let n = shifted - ROUND;
    let r = S::mul_add(n, -LN2_LO, S::mul_add(n, -LN2_HI, xc));
    // Minimax polynomial for e^r on [-ln2/2, ln2/2] (Cephes expf).
    let p = [
        1.398_2e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        0.5,
    ]
    .into_iter()
    .fold(1.987_569_1e-4, |p, c| S::mul_add(p, r, c));
    let e = S::mul_add(p * r, r, r) + 1.0;
    // 2^n: n + 127 in [1, 254] shifted into the exponent field. The mantissa
    // of `shifted` holds 2^22 + n, whose bits above the lowest nine the
    // shift drops.
    let scale = f32::from_bits(shifted.to_bits().wrapping_add(127) << 23);
    unless(x < -87.3, e * scale, 0.0)
}

/// ln x for positive normal f32, within 2 ulp; -inf for 0 and below, and
/// for denormals, which never carry meaning here.
#[inline(always)]
pub fn ln<S: Instructions>(x: f32) -> f32 {
    const SQRT_HALF: f32 = std::f32::consts::FRAC_1_SQRT_2;
    let bits = x.max(f32::MIN_POSITIVE).to_bits();
    let exponent = ((bits >> 23) as i32 - 127) as f32;
    // Mantissa in [1, 2), folded into [sqrt(1/2), sqrt(2)).
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let fold = m > 2.0 * SQRT_HALF;
    let m = if fold { m * 0.5 } else { m };
    let e = if fold { exponent + 1.0 } else { exponent };
    let f = m - 1.0;
    // Cephes logf polynomial.
    let z = f * f;
    let p = [
        -1.151_461e-1,
        1.167_699_9e-1,
        -1.242_014_1e-1,
        1.424_932_3e-1,
        -1.666_805_8e-1,
        2.000_071_4e-1,
        -2.499_999_4e-1,
        3.333_333e-1,
    ]
    .into_iter()
    .fold(7.037_683_6e-2, |p, c| S::mul_add(p, f, c));
    let y = S::mul_add(
        e,
        std::f32::consts::LN_2,
        S::mul_add(z, -0.5, p * f * z) + f,
    );
    unless(x < f32::MIN_POSITIVE, y, f32::NEG_INFINITY)
}

#[cfg(test)]
mod tests {
    use super::super::instructions::{Avx2, BATCH_LANES, Batches, InstructionSet, Portable};
    use super::*;

    fn worst_exp_error<S: Instructions>() -> f32 {
        let mut worst = 0.0f32;
        for i in 0..200_000 {
            let x = -87.0 + 175.0 * i as f32 / 200_000.0;
            let rel = (exp::<S>(x) - x.exp()).abs() / x.exp();
            worst = worst.max(rel);
        }
        assert_eq!(exp::<S>(-100.0), 0.0);
        assert_eq!(exp::<S>(0.0), 1.0);
        worst
    }

    fn worst_ln_error<S: Instructions>() -> f32 {
        let mut worst = 0.0f32;
        for i in 1..200_000 {
            let x = 10f32.powf(-30.0 + 60.0 * i as f32 / 200_000.0);
            let err = (ln::<S>(x) - x.ln()).abs() / x.ln().abs().max(1.0);
            worst = worst.max(err);
        }
        assert_eq!(ln::<S>(0.0), f32::NEG_INFINITY);
        assert_eq!(ln::<S>(1.0), 0.0);
        worst
    }

    #[test]
    fn exp_matches_std_across_range() {
        for (arithmetic, worst) in [
            // Neither uses AVX2: only their rounding differs.
            ("fused", worst_exp_error::<Avx2>()),
            ("unfused", worst_exp_error::<Portable>()),
        ] {
            assert!(worst < 3e-7, "{arithmetic}: worst relative error {worst}");
        }
    }

    #[test]
    fn ln_matches_std_across_range() {
        for (arithmetic, worst) in [
            ("fused", worst_ln_error::<Avx2>()),
            ("unfused", worst_ln_error::<Portable>()),
        ] {
            assert!(worst < 3e-7, "{arithmetic}: worst error {worst}");
        }
    }

    /// [`Lanes::pick`] over `index`, a batch at a time.
    struct PickAll<'a> {
        table: &'a [f32; 16],
        index: &'a [f32],
        out: &'a mut [f32],
    }

    impl Batches for PickAll<'_> {
        #[inline(always)]
        fn run<const N: usize, S: Instructions>(self) {
            for (out, index) in self.out.chunks_exact_mut(N).zip(self.index.chunks_exact(N)) {
                let picked = Lanes::<N>::pick::<S>(self.table, Lanes(each(|i| index[i])));
                out.copy_from_slice(&picked.0);
            }
        }
    }

    /// [`store_rows`] of lanes whose value tells their channel and lane.
    struct StoreRows<'a> {
        rows: &'a mut [[f32; 12]],
    }

    impl Batches for StoreRows<'_> {
        #[inline(always)]
        fn run<const N: usize, S: Instructions>(self) {
            let channels: [Lanes<N>; 12] = each(|c| Lanes(each(|l| (l * 100 + c) as f32)));
            store_rows::<S, N, 12>(&channels, self.rows);
        }
    }

    /// On every set the CPU has, compiled and dispatched as the batch code
    /// is: the portable loop and the AVX2 permutes alike.
    #[test]
    fn pick_reads_the_table_at_each_lane_and_clamps() {
        let table: [f32; 16] = each(|i| 100.0 + i as f32);
        // Every index, in an order that differs from lane to lane, then
        // indices outside [0, 15] and NaN, which clamp; two batches.
        let index: Vec<f32> = (0..2 * BATCH_LANES)
            .map(|i| match i {
                0..16 => ((i * 7) % 16) as f32,
                16 => -3.0,
                17 => 40.0,
                18 => f32::NAN,
                _ => (i % 16) as f32,
            })
            .collect();
        for set in InstructionSet::supported() {
            let mut picked = vec![-1.0; index.len()];
            set.run(PickAll {
                table: &table,
                index: &index,
                out: &mut picked,
            });
            for (lane, (&got, &at)) in picked.iter().zip(&index).enumerate() {
                let expected = table[if at.is_nan() {
                    0.0
                } else {
                    at.clamp(0.0, 15.0)
                } as usize];
                assert_eq!(got, expected, "{set:?}, lane {lane}, index {at}");
            }
        }
    }

    /// On every set the CPU has, as [`pick_reads_the_table_at_each_lane_and_clamps`]:
    /// the portable loop and the AVX transpose alike.
    #[test]
    fn store_rows_writes_each_lane_as_a_row() {
        // Whole groups of eight rows, and a short tail after them.
        for set in InstructionSet::supported() {
            for rows in [BATCH_LANES, 13, 5] {
                let mut out = vec![[-1.0f32; 12]; rows];
                set.run(StoreRows { rows: &mut out });
                for (l, row) in out.iter().enumerate() {
                    let expected: [f32; 12] = each(|c| (l * 100 + c) as f32);
                    assert_eq!(*row, expected, "{set:?}, {rows} rows, row {l}");
                }
            }
        }
    }
}
