//! glass-ahrs, the native application: a GPS/inertial attitude and heading reference
//! system after Gebre-Egziabher, Hayward and Powell (Stanford), with a glass-cockpit
//! attitude display.
//!
//! The layers below it are crates of their own (see ARCHITECTURE.md): the estimation core
//! [`glass_core`], the recording format [`glass_format`], the display [`glass_display`],
//! the carrier-phase solver [`glass_gnss`] and the simulator [`glass_sim`]. This crate joins
//! them: [`pass`] and [`replay`] feed recordings to the filter, [`carrier`] to the
//! carrier-phase solver, [`eval`] judges the result, [`sensor`]
//! reads serial ports, [`window`] is the desktop window, [`serve`] the tablet page and its
//! state WebSocket, and [`cli`] holds the commands.

pub mod carrier;
pub mod cli;
pub mod convert;
pub mod delay;
pub mod eval;
pub mod gdl90;
pub mod pass;
pub mod rate_table;
pub mod replay;
pub mod rpyl;
pub mod sensor;
pub mod serve;
pub mod simulate;
pub mod thermal;
pub mod tumble;
pub mod window;
