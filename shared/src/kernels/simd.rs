//! Runs an elementwise loop compiled for the widest vector instructions this CPU has.
//!
//! The workspace is compiled for baseline x86-64 (SSE2), so a plain loop vectorises 4 floats
//! wide even on an AVX-512 machine. [`vectorized`] runs a closure (or any `pulp::WithSimd`
//! operation) through `pulp`'s runtime
//! dispatch: on a CPU with AVX-512 (or AVX2 + FMA) the closure body is inlined into a function
//! compiled for those features, so the same scalar Rust auto-vectorises 16 (or 8) wide. It
//! stays safe code: `pulp` checks the CPU once and does the `target_feature` call itself.
//! Every function the closure calls must be `#[inline(always)]` to be recompiled, and LLVM
//! may still keep a large closure out of line (then it runs at baseline width): for a larger
//! loop, pass a type implementing `pulp::WithSimd` with an `#[inline(always)]` `with_simd`
//! instead, which forces the body into the feature-compiled function.

use std::sync::OnceLock;

/// The dispatcher for this CPU, detected once.
fn arch() -> pulp::Arch {
    static ARCH: OnceLock<pulp::Arch> = OnceLock::new();
    *ARCH.get_or_init(pulp::Arch::new)
}

/// `op` (a closure `|| ...` or a `pulp::WithSimd` type), compiled for the widest vector unit
/// the CPU has (AVX-512, AVX2, or baseline).
#[inline(always)]
pub fn vectorized<Op: pulp::WithSimd>(op: Op) -> Op::Output {
    arch().dispatch(op)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_dispatched_closure_runs_and_returns() {
        let mut v: Vec<f32> = (0..1000).map(|i| i as f32).collect();
        let s = super::vectorized(|| {
            for x in v.iter_mut() {
                *x *= 2.0;
            }
            v.iter().sum::<f32>()
        });
        assert_eq!(s, 999_000.0);
        assert_eq!(v[999], 1998.0);
    }
}
