//! A hand-derived forward and backward pass for the TD3 update of the paper's networks,
//! without burn's autodiff tape: flat `f32` weights ([`layout`]), matrix products straight
//! through the `gemm` crate ([`gemm`]), bias + CELU fused into each product's epilogue
//! ([`elementwise`]), the max over agents with its argmax kept for the backward pass
//! ([`encoder`]), and activations in buffers that are reused from update to update, so that
//! an update allocates nothing once the buffers have grown to the batch.
//!
//! Every function here is pure: weights and inputs in, activations and gradients out. The
//! TD3 algorithm that strings them together is `crate::td3`; its gradients are checked
//! against burn's autodiff through the reference path (`crate::reference`) in
//! [`grad_check`](self) tests.

pub mod actor;
pub mod critic;
pub mod elementwise;
pub mod encoder;
pub mod gemm;
pub mod layout;
pub mod moments;
#[cfg(test)]
mod grad_check;

use std::ops::Range;
use yana_shared::model::ObsBatch;
use yana_shared::NODE_DIM;

/// A batch of ego observations (or some of its rows) as slices.
#[derive(Clone, Copy, Debug)]
pub struct ObsView<'a> {
    /// Samples B.
    pub n: usize,
    /// Edge slots per sample K.
    pub k: usize,
    /// Values per edge D (7, or 10 with edge types).
    pub d: usize,
    /// `[B, 25]`.
    pub node: &'a [f32],
    /// `[B, K, D]`.
    pub edges: &'a [f32],
    /// `[B, K]`, `None`: every slot takes part in the max.
    pub mask: Option<&'a [f32]>,
}

impl<'a> ObsView<'a> {
    /// The whole batch.
    pub fn of(b: &'a ObsBatch) -> Self {
        Self { n: b.n, k: b.k, d: b.d, node: &b.node, edges: &b.edges, mask: b.mask.as_deref() }
    }

    /// Samples `r` only.
    pub fn rows(self, r: Range<usize>) -> Self {
        let (k, d) = (self.k, self.d);
        Self {
            n: r.len(),
            k,
            d,
            node: &self.node[r.start * NODE_DIM..r.end * NODE_DIM],
            edges: &self.edges[r.start * k * d..r.end * k * d],
            mask: self.mask.map(|m| &m[r.start * k..r.end * k]),
        }
    }
}
