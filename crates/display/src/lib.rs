//! The cockpit display of glass-ahrs: the wgpu pipelines ([`render`]), the egui cockpit
//! screen drawn over them and the headless host that draws it into an offscreen texture
//! ([`ui`]), the charts the tools draw the same way, and the state the box streams to the
//! cockpit page ([`wire`]).
//!
//! It knows the core's estimates and its own [`render::Frame`], nothing of recordings or
//! ports, and builds for `wasm32-unknown-unknown`: the window, the headless `render`
//! command and the browser page draw with the same code.

pub mod render;
pub mod ui;
pub mod wire;
