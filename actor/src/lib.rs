//! yana's actor: the multi-robot simulator ([`sim`]) and, later, the worker that acts with
//! the latest policy and publishes whole-scene transitions.

pub mod sim;
