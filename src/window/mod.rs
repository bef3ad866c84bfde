//! The desktop windows (eframe): the replay window with its controls ([`app`]) and the live
//! window with its source panel ([`live`]), both drawing the display crate's cockpit.

pub mod app;
pub mod live;
