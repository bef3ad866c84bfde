//! glass-ahrs: a GPS/inertial attitude and heading reference system after Gebre-Egziabher,
//! Hayward and Powell (Stanford), with a glass-cockpit attitude display.
//!
//! The flow a gyro sample takes (see ARCHITECTURE.md): [`sim`] or a recording ([`record`])
//! feeds [`fusion`], whose estimate is written back to recordings, judged by [`eval`], and
//! shown by [`ui`] through the wgpu pipelines of [`render`]. [`replay`] gives random access
//! to a recording's fused state. [`cli`] holds the commands.

pub mod allan;
pub mod cli;
pub mod eval;
pub mod fusion;
pub mod gains;
pub mod gnss;
pub mod record;
pub mod render;
pub mod replay;
pub mod sensor;
pub mod sim;
pub mod ui;
