//! The cockpit page's files, inside the binary: the HTML, the manifest and icon from
//! `crates/web/static`, the JavaScript and WebAssembly that `build.rs` made of `crates/web`.

/// One file of the page.
pub struct File {
    /// Its path on the server.
    pub path: &'static str,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its bytes.
    pub body: &'static [u8],
    /// The same, gzipped, for the large files (sent when the browser accepts gzip).
    pub gzipped: Option<&'static [u8]>,
}

/// Every file the page needs.
pub const FILES: [File; 5] = [
    File {
        path: "/",
        content_type: "text/html; charset=utf-8",
        body: include_bytes!("../../crates/web/static/index.html"),
        gzipped: None,
    },
    File {
        path: "/glass_web.js",
        content_type: "text/javascript; charset=utf-8",
        body: include_bytes!(concat!(env!("OUT_DIR"), "/glass_web.js")),
        gzipped: Some(include_bytes!(concat!(env!("OUT_DIR"), "/glass_web.js.gz"))),
    },
    File {
        path: "/glass_web_bg.wasm",
        content_type: "application/wasm",
        body: include_bytes!(concat!(env!("OUT_DIR"), "/glass_web_bg.wasm")),
        gzipped: Some(include_bytes!(concat!(
            env!("OUT_DIR"),
            "/glass_web_bg.wasm.gz"
        ))),
    },
    File {
        path: "/manifest.webmanifest",
        content_type: "application/manifest+json",
        body: include_bytes!("../../crates/web/static/manifest.webmanifest"),
        gzipped: None,
    },
    File {
        path: "/icon.svg",
        content_type: "image/svg+xml",
        body: include_bytes!("../../crates/web/static/icon.svg"),
        gzipped: None,
    },
];

/// The file served at `path` (`/index.html` is `/`).
#[must_use]
pub fn file(path: &str) -> Option<&'static File> {
    let path = if path == "/index.html" { "/" } else { path };
    FILES.iter().find(|f| f.path == path)
}
