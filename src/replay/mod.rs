//! Replaying a recording for the desktop: the random access and playback of
//! [`glass_format::replay`] (shared with the browser), on a thread of its own
//! ([`player::Player`]).

pub use glass_format::replay::{Control, Replay, ReplayError, Snapshot};

pub mod player;
