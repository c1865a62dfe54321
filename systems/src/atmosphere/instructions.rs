//! Which vector instructions run the batched loops of the table build and
//! of the vertex colours.
//!
//! The loops are written once, generic over their batch width N (see
//! [`super::lanes`]), and compiled three times: plainly, inside an AVX2
//! function and inside an AVX-512 function, where LLVM turns each per-lane
//! loop into a few vector instructions (see [`BATCH_LANES`]). The widest
//! set the CPU has is used, unless a caller limits it with
//! [`InstructionSet::limit`] to measure or test a narrower one.
//!
//! [`InstructionSet::run`] is the one place that looks at the CPU. It
//! hands the batch code the chosen set as a type, an [`Instructions`], and
//! every choice below it that depends on the set (how multiply-adds round,
//! whether the table filter, [`Lanes::pick`](super::lanes::Lanes::pick) and
//! [`store_rows`](super::lanes::store_rows) take their AVX2 kernels) is
//! made at compile time from that type. So a limit governs all of it.
//!
//! Every set does the same operations in the same order; the AVX2 and
//! AVX-512 batches fuse their multiply-adds and the portable ones do not
//! (see [`Instructions::FUSED`]), so those two agree with each other to the
//! bit and with the portable batches to a few parts in 1e5: a rounding
//! apart in the logarithms that place the nodes moves the nodes a little.

use std::cell::Cell;

/// The instruction sets the batches are compiled for, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum InstructionSet {
    /// No target features: what the baseline CPU allows.
    Portable,
    /// AVX2 and FMA: a value of a batch fills four 256-bit registers.
    Avx2,
    /// AVX-512F: a value of a batch fills two 512-bit registers.
    Avx512,
}

/// Values per batch, in every set: more than one register's worth.
/// The batch code is long chains of dependent exp, ln, square roots and
/// divisions; with one register a value (8 lanes AVX2, 16 AVX-512) the core
/// mostly waits on them, and with several it overlaps independent ones.
/// Measured on vertex colours, one core: AVX2 5.5 M/s at 8 lanes, 8.2 at
/// 16, 10.1 at 32; AVX-512 7.4 at 16, 10.9 at 32, 7.7 at 48; at 64 LLVM no
/// longer unrolls the lane loops and AVX2 falls to 2.9.
pub const BATCH_LANES: usize = 32;

thread_local! {
    /// The widest set this thread's callers allow.
    static LIMIT: Cell<InstructionSet> = const { Cell::new(InstructionSet::Avx512) };
}

impl InstructionSet {
    /// Every set, narrowest first.
    pub const ALL: [Self; 3] = [Self::Portable, Self::Avx2, Self::Avx512];

    /// The widest set this CPU supports.
    pub fn detected() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Self::Avx2;
            }
        }
        Self::Portable
    }

    /// Every set this CPU supports, narrowest first.
    pub fn supported() -> impl Iterator<Item = Self> {
        Self::ALL.into_iter().filter(|&set| set <= Self::detected())
    }

    /// The set that work started on this thread now runs with: the widest
    /// detected, within any [`limit`](Self::limit) in force.
    pub fn current() -> Self {
        Self::detected().min(LIMIT.with(Cell::get))
    }

    /// Runs `work` with the batched loops it starts on this thread limited
    /// to this set (or to the widest detected, if that is narrower).
    pub fn limit<T>(self, work: impl FnOnce() -> T) -> T {
        let previous = LIMIT.with(|limit| limit.replace(self));
        // Restored even if `work` unwinds, so a failed test cannot leak its
        // limit into the next one on the same thread.
        struct Restore(InstructionSet);
        impl Drop for Restore {
            fn drop(&mut self) {
                LIMIT.with(|limit| limit.set(self.0));
            }
        }
        let _restore = Restore(previous);
        work()
    }

    /// Runs `work` compiled for this set. The caller has checked that the
    /// CPU supports it, which [`current`](Self::current) guarantees.
    pub(crate) fn run(self, work: impl Batches) {
        debug_assert!(self <= Self::detected(), "{self:?} is not supported here");
        match self {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the set came from `current`, so the CPU has AVX-512F.
            Self::Avx512 => unsafe { run_avx512(work) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above, for AVX2 and FMA.
            Self::Avx2 => unsafe { run_avx2(work) },
            _ => work.run::<BATCH_LANES, Portable>(),
        }
    }
}

/// Work done in batches of N lanes, compiled for the instruction set `S`.
/// `run` must be `#[inline(always)]`, and so must everything it calls that
/// does lane work, so that it is compiled inside the target-feature
/// function that calls it: an out-of-line call is compiled without them.
pub(crate) trait Batches {
    fn run<const N: usize, S: Instructions>(self);
}

/// An instruction set as a type, which the batch code is generic over.
///
/// Code compiled for a set with [`AVX2`](Self::AVX2) runs its kernels
/// without checking the CPU, so it may run only where the CPU has AVX2 and
/// FMA: batch code gets [`Avx2`] or [`Avx512`] only from
/// [`InstructionSet::run`], which the set's support was checked for, and
/// tests of the kernels go through it too.
pub(crate) trait Instructions {
    /// Whether the set has AVX2 and FMA, and so AVX: the hand-written
    /// kernels of eight lanes use them.
    const AVX2: bool;
    /// Whether [`mul_add`](Self::mul_add) rounds once.
    const FUSED: bool;

    /// `a * b + c`, rounded once if [`FUSED`](Self::FUSED). The polynomials
    /// of `exp` and `ln` and the table's bilinear filter are chains of them,
    /// and one fused instruction a step halves their length. Where the set
    /// has none, a fused multiply-add is a libm call per lane, so those
    /// batches round twice instead.
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        if Self::FUSED {
            a.mul_add(b, c)
        } else {
            a * b + c
        }
    }
}

/// [`InstructionSet::Portable`]: two roundings a multiply-add, and the
/// portable loops everywhere. The table build rounds this way on every
/// set, so that every CPU builds the same table.
pub(crate) struct Portable;

/// [`InstructionSet::Avx2`]: fused multiply-adds and the AVX2 kernels.
pub(crate) struct Avx2;

/// [`InstructionSet::Avx512`]: as [`Avx2`], in twice as wide registers.
pub(crate) struct Avx512;

impl Instructions for Portable {
    const AVX2: bool = false;
    const FUSED: bool = false;
}

impl Instructions for Avx2 {
    const AVX2: bool = true;
    const FUSED: bool = true;
}

impl Instructions for Avx512 {
    const AVX2: bool = true;
    const FUSED: bool = true;
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(work: impl Batches) {
    work.run::<BATCH_LANES, Avx2>();
}

// AVX-512F implies AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512(work: impl Batches) {
    work.run::<BATCH_LANES, Avx512>();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_limit_narrows_and_is_restored() {
        let widest = InstructionSet::current();
        assert_eq!(widest, InstructionSet::detected());
        InstructionSet::Portable.limit(|| {
            assert_eq!(InstructionSet::current(), InstructionSet::Portable);
            // A wider limit inside cannot exceed what the CPU has.
            InstructionSet::Avx512.limit(|| assert_eq!(InstructionSet::current(), widest));
            assert_eq!(InstructionSet::current(), InstructionSet::Portable);
        });
        assert_eq!(InstructionSet::current(), widest);
        let unwound = std::panic::catch_unwind(|| {
            InstructionSet::Portable.limit(|| panic!("work failed"));
        });
        assert!(unwound.is_err());
        assert_eq!(InstructionSet::current(), widest);
    }
}
