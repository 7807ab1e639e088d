//! yana's own burn backend operations, beside the contract rather than part of it: the
//! networks of [`crate::model`] call [`celu`] and [`agent_max`], and the learner's hand-derived
//! pass and fused Adam reuse their loops ([`simd`], [`flex`]).
//!
//! The autodiff backward of [`celu`] and [`agent_max`] is compiled only with the `autodiff`
//! feature (enabled by the learner's `reference` feature, i.e. its burn oracle, and in tests);
//! no process of a training run uses burn's autodiff.

pub mod agent_attention;
pub mod agent_max;
pub mod celu;
pub mod flex;
pub mod simd;
