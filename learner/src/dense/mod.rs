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

pub mod critic;
pub mod moments;
#[cfg(test)]
mod grad_check;

// The actor's forward and backward, the encoders, the products and the layouts live in
// `yana_shared::dense`, where the actors' inference uses them too.
pub use yana_shared::dense::{actor, elementwise, encoder, gemm, layout, ObsView};
