//! yana's actor: the multi-robot simulator ([`sim`]), the policy with its exploration
//! ([`policy`]), the ORCA baseline ([`orca`]), the seeded evaluation ([`evaluate`]) and the worker that runs an actor
//! process ([`worker`]) or the evaluator process ([`evaluator`]); recordings watch a scene
//! through [`observer`].

pub mod bench;
pub mod evaluate;
pub mod evaluator;
pub mod observer;
pub mod orca;
pub mod policy;
pub mod shield;
pub mod sim;
pub mod trial;
pub mod worker;
