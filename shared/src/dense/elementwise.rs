//! The elementwise passes of the dense TD3 pass: the layers' epilogues (bias and CELU in one
//! pass over a product's output), CELU's backward, bias gradients, and the flat-buffer
//! updates (gradient sums, soft target updates). Each loop is compiled for the widest vector
//! unit of the CPU (`crate::kernels::simd`); the heavy ones are `pulp::WithSimd` types so that
//! their bodies are sure to be inlined into the feature-compiled function.
//!
//! Matrices are row-major with a row stride (`stride ≥ cols`), so a loop can run over the
//! first columns of a wider matrix (the node block of the state embedding).

use pulp::{Simd, WithSimd};
use crate::kernels::celu::{celu_derivative_from_output, celu_scalar};
use crate::kernels::simd::vectorized;

/// Rows `0..rows` of a strided matrix, each `cols` wide.
#[inline(always)]
fn rows_mut(y: &mut [f32], rows: usize, cols: usize, stride: usize) -> impl Iterator<Item = &mut [f32]> {
    y.chunks_mut(stride).take(rows).map(move |r| &mut r[..cols])
}

#[inline(always)]
fn rows_ref(y: &[f32], rows: usize, cols: usize, stride: usize) -> impl Iterator<Item = &[f32]> {
    y.chunks(stride).take(rows).map(move |r| &r[..cols])
}

/// `y[r, j] = CELU(y[r, j] + bias[j])`: the epilogue of a hidden layer.
///
/// # Shapes
/// - `y`: `[rows, bias.len()]` with row stride `stride`
pub fn bias_celu(y: &mut [f32], rows: usize, stride: usize, bias: &[f32]) {
    struct Op<'a>(&'a mut [f32], usize, usize, &'a [f32]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(y, rows, stride, bias) = self;
            for row in rows_mut(y, rows, bias.len(), stride) {
                for (v, &b) in row.iter_mut().zip(bias) {
                    *v = celu_scalar(*v + b);
                }
            }
        }
    }
    vectorized(Op(y, rows, stride, bias))
}

/// `y[r, j] += bias[j]`: the epilogue of an output layer.
///
/// # Shapes
/// - `y`: `[rows, bias.len()]`, contiguous
pub fn add_bias(y: &mut [f32], rows: usize, bias: &[f32]) {
    for row in rows_mut(y, rows, bias.len(), bias.len()) {
        for (v, &b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
}

/// The critic's TFC layer epilogue: `z[r, j] = CELU(z[r, j] + bias[j] + a[r, 0] w[0, j] +
/// a[r, 1] w[1, j])`, i.e. the action path's product (no bias of its own) fused into the
/// state path's epilogue.
///
/// # Shapes
/// - `z`: `[rows, H]`, `bias`: `[H]`, `a`: `[rows, 2]`, `w`: `[2, H]`
pub fn tfc_celu(z: &mut [f32], rows: usize, bias: &[f32], a: &[f32], w: &[f32]) {
    struct Op<'a>(&'a mut [f32], usize, &'a [f32], &'a [f32], &'a [f32]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(z, rows, bias, a, w) = self;
            let h = bias.len();
            let (w0, w1) = w.split_at(h);
            for (row, a) in rows_mut(z, rows, h, h).zip(a.chunks_exact(2)) {
                let (a0, a1) = (a[0], a[1]);
                for (((v, &b), &w0), &w1) in row.iter_mut().zip(bias).zip(w0).zip(w1) {
                    *v = celu_scalar((*v + b) + (a0 * w0 + a1 * w1));
                }
            }
        }
    }
    vectorized(Op(z, rows, bias, a, w))
}

/// `dy[r, j] *= CELU'(·)`, from the layer's output `y`: turns the gradient of a hidden layer's
/// output into that of its pre-activation, in place.
///
/// # Shapes
/// - `y`, `dy`: `[rows, cols]`, both with row stride `stride`
pub fn celu_backward(y: &[f32], dy: &mut [f32], rows: usize, cols: usize, stride: usize) {
    struct Op<'a>(&'a [f32], &'a mut [f32], [usize; 3]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(y, dy, [rows, cols, stride]) = self;
            for (d, y) in rows_mut(dy, rows, cols, stride).zip(rows_ref(y, rows, cols, stride)) {
                for (d, &y) in d.iter_mut().zip(y) {
                    *d *= celu_derivative_from_output(y);
                }
            }
        }
    }
    vectorized(Op(y, dy, [rows, cols, stride]))
}

/// The critic's output layer backward to its hidden layer's pre-activation:
/// `dz[r, j] = (dq[r] · w[j]) · CELU'(·)` from the hidden output `h`.
///
/// # Shapes
/// - `dq`: `[rows]`, `w`: `[H]`, `h` and `dz`: `[rows, H]`
pub fn outer_celu_backward(dq: &[f32], w: &[f32], h: &[f32], dz: &mut [f32]) {
    struct Op<'a>(&'a [f32], &'a [f32], &'a [f32], &'a mut [f32]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(dq, w, h, dz) = self;
            let n = w.len();
            for ((d, h), &g) in dz.chunks_exact_mut(n).zip(h.chunks_exact(n)).zip(dq) {
                for ((d, &h), &w) in d.iter_mut().zip(h).zip(w) {
                    *d = (g * w) * celu_derivative_from_output(h);
                }
            }
        }
    }
    vectorized(Op(dq, w, h, dz))
}

/// `out[j] = Σ_r dz[r, j]`: a bias gradient.
///
/// # Shapes
/// - `dz`: `[rows, out.len()]` with row stride `stride`
pub fn column_sums(dz: &[f32], rows: usize, stride: usize, out: &mut [f32]) {
    vectorized(|| {
        out.fill(0.0);
        for row in rows_ref(dz, rows, out.len(), stride) {
            for (o, &v) in out.iter_mut().zip(row) {
                *o += v;
            }
        }
    })
}

/// `a += b`, elementwise.
pub fn add_assign(a: &mut [f32], b: &[f32]) {
    assert_eq!(a.len(), b.len());
    vectorized(|| {
        for (a, &b) in a.iter_mut().zip(b) {
            *a += b;
        }
    })
}

/// `target ← target + τ (online − target)`, elementwise: TD3's soft target update, with the
/// arithmetic of burn's `t + (o − t) · τ` that the reference path uses.
pub fn soft_update(target: &mut [f32], online: &[f32], tau: f32) {
    assert_eq!(target.len(), online.len());
    vectorized(|| {
        for (t, &o) in target.iter_mut().zip(online) {
            *t += (o - *t) * tau;
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn celu(x: f32) -> f32 {
        if x > 0.0 { x } else { x.exp() - 1.0 }
    }

    #[test]
    fn epilogues_touch_only_their_columns_and_match_the_definition() {
        let (rows, cols, stride) = (3, 5, 8);
        let mut y: Vec<f32> = (0..rows * stride).map(|i| i as f32 * 0.37 - 4.0).collect();
        let before = y.clone();
        let bias = [0.5, -1.0, 0.0, 2.0, -3.0];
        bias_celu(&mut y, rows, stride, &bias);
        for r in 0..rows {
            for j in 0..stride {
                let (got, x) = (y[r * stride + j], before[r * stride + j]);
                if j < cols {
                    assert!((got - celu(x + bias[j])).abs() < 1e-6, "({r}, {j})");
                } else {
                    assert_eq!(got, x);
                }
            }
        }
        let mut d = vec![2.0; rows * stride];
        celu_backward(&y, &mut d, rows, cols, stride);
        for r in 0..rows {
            for j in 0..stride {
                let (got, out) = (d[r * stride + j], y[r * stride + j]);
                let want = if j >= cols || out > 0.0 { 2.0 } else { 2.0 * (out + 1.0) };
                assert_eq!(got, want);
            }
        }
        let mut s = [9.0; 5];
        column_sums(&before, rows, stride, &mut s);
        for (j, s) in s.iter().enumerate() {
            assert_eq!(*s, (0..rows).map(|r| before[r * stride + j]).sum::<f32>());
        }
    }

    #[test]
    fn the_tfc_epilogue_adds_the_action_path() {
        let (rows, h) = (2, 3);
        let mut z = vec![0.1, -0.2, 0.3, -2.0, 1.0, 0.0];
        let z0 = z.clone();
        let (b, a, w) = ([0.1, 0.2, -0.3], [0.5, -1.0, 2.0, 0.25], [1.0, 2.0, 3.0, -1.0, 0.5, 0.0]);
        tfc_celu(&mut z, rows, &b, &a, &w);
        for r in 0..rows {
            for j in 0..h {
                let x = z0[r * h + j] + b[j] + a[2 * r] * w[j] + a[2 * r + 1] * w[h + j];
                assert!((z[r * h + j] - celu(x)).abs() < 1e-6);
            }
        }
        let mut t = vec![1.0, 2.0];
        soft_update(&mut t, &[3.0, 2.0], 0.25);
        assert_eq!(t, vec![1.5, 2.0]);
    }
}
