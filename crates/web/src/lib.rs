//! The cockpit page: the display crate's [`cockpit_ui`] and wgpu pipelines in a browser
//! (WebAssembly, eframe's web runner, wgpu on WebGL2), drawing the state the box streams
//! over the WebSocket `/state` (see [`glass_display::wire`]).
//!
//! The page never shows a frozen horizon that looks good: with no state for
//! [`glass_display::ui::STALE_SECS`] it draws ATT FAIL, and it reconnects by itself with
//! backoff. It also replays a recording the user opens (file picker or drag and drop),
//! fused in the page by the same playback and drawn by the same replay screen as the
//! desktop window. Natively this crate is empty; the box serves its WebAssembly build.
//!
//! [`cockpit_ui`]: glass_display::ui::cockpit_ui

#[cfg(target_arch = "wasm32")]
mod controls;
#[cfg(target_arch = "wasm32")]
mod local;
#[cfg(target_arch = "wasm32")]
mod page;

/// Starts the page on the canvas `#cockpit` (called by the bundle's JavaScript on load).
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen(start)]
pub fn start() {
    page::start();
}
