//! The read's and the plates' hot loops compiled for the widest vector instructions the processor
//! has (AVX2 on most x86-64 machines of the last ten years), chosen when they run: the binary
//! itself targets the x86-64 baseline (SSE2, two doubles an instruction), and choosing at run
//! time takes `unsafe`, which this crate forbids: `pulp` does it (`Arch::dispatch`, its own
//! checked `unsafe`). The loops are plain Rust; compiled with those instructions, the compiler
//! works on four doubles at once where it worked on two. Additions, subtractions,
//! multiplications and divisions give the same values to the bit whatever the instructions
//! (Rust never fuses a multiply and an add on its own), so the results do not depend on the
//! machine (tested: [`Kernel::run`] without the dispatch against it).
//!
//! Only what a kernel's `run` inlines is compiled for the wider instructions: its functions are
//! `#[inline(always)]`, and a call the compiler keeps out of line runs as before.

/// A loop to run with the widest instructions.
pub(crate) trait Kernel {
    /// What the loop gives.
    type Output;
    /// The loop (`#[inline(always)]` in every implementation).
    fn run(self) -> Self::Output;
}

/// Run `kernel` compiled for the processor's widest vector instructions.
pub(crate) fn widest<K: Kernel>(kernel: K) -> K::Output {
    pulp::Arch::new().dispatch(Wide(kernel))
}

struct Wide<K>(K);

impl<K: Kernel> pulp::WithSimd for Wide<K> {
    type Output = K::Output;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> K::Output {
        self.0.run()
    }
}
