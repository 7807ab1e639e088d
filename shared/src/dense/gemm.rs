//! Matrix products for the dense TD3 pass, through the `gemm` crate (the kernel burn-flex
//! itself calls), without burn's tensors: no allocation, no output copy, strided operands.
//!
//! `gemm::gemm` is an `unsafe fn` over raw pointers and strides. This is the one module of the
//! workspace that allows `unsafe` code, and only for that call: [`MatRef`] and [`MatMut`]
//! check at construction that every element their shape and strides address lies inside
//! their slice, and [`matmul`] checks that the shapes agree, so the call only ever reads and
//! writes inside the borrowed slices. Products run on the calling thread
//! (`Parallelism::None`); the TD3 update parallelises over whole passes instead.
#![allow(unsafe_code)]

/// A read-only matrix view: element `(i, j)` is `data[i * row_stride + j * col_stride]`.
#[derive(Clone, Copy, Debug)]
pub struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

/// Whether a `rows × cols` matrix with these strides fits in `len` elements.
fn fits(len: usize, rows: usize, cols: usize, row_stride: usize, col_stride: usize) -> bool {
    rows == 0 || cols == 0 || (rows - 1) * row_stride + (cols - 1) * col_stride < len
}

impl<'a> MatRef<'a> {
    /// A row-major `rows × cols` matrix at the start of `data`.
    ///
    /// # Panics
    /// If `data` holds fewer than `rows * cols` elements.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self::strided(data, rows, cols, cols, 1)
    }

    /// A matrix with explicit strides (in elements).
    ///
    /// # Panics
    /// If an addressed element lies outside `data`.
    pub fn strided(data: &'a [f32], rows: usize, cols: usize, row_stride: usize, col_stride: usize) -> Self {
        assert!(fits(data.len(), rows, cols, row_stride, col_stride), "a {rows}×{cols} view (strides {row_stride}, {col_stride}) of {} elements", data.len());
        Self { data, rows, cols, row_stride, col_stride }
    }

    /// The transpose, as a view of the same elements.
    pub fn t(self) -> Self {
        Self { rows: self.cols, cols: self.rows, row_stride: self.col_stride, col_stride: self.row_stride, ..self }
    }
}

/// A writable row-major matrix view: row `i` is `data[i * row_stride..][..cols]`, with
/// `row_stride ≥ cols`, so no two elements share an address.
#[derive(Debug)]
pub struct MatMut<'a> {
    data: &'a mut [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
}

impl<'a> MatMut<'a> {
    /// A row-major `rows × cols` matrix at the start of `data`.
    ///
    /// # Panics
    /// If `data` holds fewer than `rows * cols` elements.
    pub fn new(data: &'a mut [f32], rows: usize, cols: usize) -> Self {
        Self::strided(data, rows, cols, cols)
    }

    /// Rows `row_stride` elements apart (the first `cols` columns of a wider matrix).
    ///
    /// # Panics
    /// If `row_stride < cols` or an addressed element lies outside `data`.
    pub fn strided(data: &'a mut [f32], rows: usize, cols: usize, row_stride: usize) -> Self {
        assert!(row_stride >= cols || rows <= 1, "row stride {row_stride} below {cols} columns");
        assert!(fits(data.len(), rows, cols, row_stride, 1), "a {rows}×{cols} view (row stride {row_stride}) of {} elements", data.len());
        Self { data, rows, cols, row_stride }
    }
}

/// Whether [`matmul`] replaces the destination or adds to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Write {
    /// `dst = lhs · rhs`.
    Overwrite,
    /// `dst += lhs · rhs`.
    Accumulate,
}

/// `dst = lhs · rhs` or `dst += lhs · rhs` (`write`).
///
/// # Shapes
/// - `lhs`: `[m, k]`, `rhs`: `[k, n]`, `dst`: `[m, n]`
///
/// # Panics
/// If the shapes do not agree.
pub fn matmul(dst: MatMut<'_>, lhs: MatRef<'_>, rhs: MatRef<'_>, write: Write) {
    let (m, n, k) = (dst.rows, dst.cols, lhs.cols);
    assert!(lhs.rows == m && rhs.rows == k && rhs.cols == n, "[{}, {}] · [{}, {}] into [{m}, {n}]", lhs.rows, lhs.cols, rhs.rows, rhs.cols);
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if write == Write::Overwrite {
            for r in 0..m {
                dst.data[r * dst.row_stride..][..n].fill(0.0);
            }
        }
        return;
    }
    let s = |x: usize| x as isize;
    // SAFETY: the views' constructors checked that every element addressed by their shape and
    // strides lies inside their slices, and the assertion above that the three shapes agree,
    // so gemm reads `lhs` and `rhs` and writes `dst` only inside the borrowed slices. `dst` is
    // borrowed mutably, so it cannot overlap the shared borrows of `lhs` and `rhs`, and its
    // row-major layout with `row_stride ≥ cols` gives every element its own address. `f32` is
    // one of gemm's supported types, so its type dispatch does not panic.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.data.as_mut_ptr(),
            1,
            s(dst.row_stride),
            write == Write::Accumulate,
            lhs.data.as_ptr(),
            s(lhs.col_stride),
            s(lhs.row_stride),
            rhs.data.as_ptr(),
            s(rhs.col_stride),
            s(rhs.row_stride),
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    #[test]
    fn products_transposes_strides_and_accumulation_match_a_naive_loop() {
        let (m, k, n) = (13, 9, 7);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7) % 11) as f32 - 5.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5) % 13) as f32 - 6.0).collect();
        let want = naive(&a, &b, m, k, n);
        let mut c = vec![1.0; m * n];
        matmul(MatMut::new(&mut c, m, n), MatRef::new(&a, m, k), MatRef::new(&b, k, n), Write::Overwrite);
        assert_eq!(c, want);
        matmul(MatMut::new(&mut c, m, n), MatRef::new(&a, m, k), MatRef::new(&b, k, n), Write::Accumulate);
        assert_eq!(c, want.iter().map(|v| 2.0 * v).collect::<Vec<_>>());
        // aᵀ stored as [k, m], viewed transposed; the result into columns 2.. of a wider matrix.
        let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
        let mut wide = vec![-7.0; m * (n + 3)];
        matmul(MatMut::strided(&mut wide[2..], m, n, n + 3), MatRef::new(&at, k, m).t(), MatRef::new(&b, k, n), Write::Overwrite);
        for i in 0..m {
            assert_eq!(&wide[i * (n + 3) + 2..][..n], &want[i * n..][..n]);
            assert_eq!(wide[i * (n + 3)..][..2], [-7.0, -7.0], "columns outside the view are untouched");
        }
        // An empty inner dimension gives zeros.
        let mut z = vec![3.0; 4];
        matmul(MatMut::new(&mut z, 2, 2), MatRef::new(&[], 2, 0), MatRef::new(&[], 0, 2), Write::Overwrite);
        assert_eq!(z, vec![0.0; 4]);
    }

    #[test]
    #[should_panic(expected = "view")]
    fn a_view_larger_than_its_slice_is_refused() {
        let _ = MatRef::new(&[0.0; 5], 2, 3);
    }
}
