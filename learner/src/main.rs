//! The learner process (the worker that drives `yana_learner` over IPC comes later).

fn main() {}
