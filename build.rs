//! Builds the cockpit page (`crates/web`) for the browser and leaves it in `OUT_DIR`, so
//! the one binary holds everything the page needs (a cockpit has no internet and no CDN).
//!
//! A nested `cargo build --target wasm32-unknown-unknown -p glass-web` in its own target
//! folder (`target/web`), then wasm-bindgen's generator (the library the
//! `wasm-bindgen` command line is made of, at the exact version of the `wasm-bindgen`
//! crate in Cargo.lock) for `--target web`. The wasm32 target is added with rustup when
//! missing. `GLASS_AHRS_WEB=skip` builds without the page (a placeholder that says so),
//! for quick native builds; CI and the README's commands never set it.

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

const TARGET: &str = "wasm32-unknown-unknown";

fn main() {
    let root =
        PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    for input in [
        "crates/web",
        "crates/display",
        "crates/format",
        "crates/core",
        "shaders",
        "assets/fonts",
        "Cargo.lock",
    ] {
        println!("cargo::rerun-if-changed={}", root.join(input).display());
    }
    println!("cargo::rerun-if-env-changed=GLASS_AHRS_WEB");
    if env::var("GLASS_AHRS_WEB").as_deref() == Ok("skip") {
        placeholder(&out);
        return;
    }
    ensure_target();
    let target_dir = root.join("target").join("web");
    let cargo = env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let mut build = Command::new(cargo);
    build
        .args([
            "build",
            "--release",
            "--locked",
            "--target",
            TARGET,
            "-p",
            "glass-web",
        ])
        .arg("--target-dir")
        .arg(&target_dir)
        .current_dir(&root);
    // The outer build's flags and wrappers (clippy, coverage) are for the host.
    for var in [
        "RUSTFLAGS",
        "CARGO_ENCODED_RUSTFLAGS",
        "RUSTC_WRAPPER",
        "RUSTC_WORKSPACE_WRAPPER",
        "CLIPPY_ARGS",
        "CARGO_TARGET_DIR",
        "CARGO_BUILD_TARGET",
        "CARGO_PRIMARY_PACKAGE",
    ] {
        build.env_remove(var);
    }
    let status = build
        .status()
        .unwrap_or_else(|e| panic!("cannot run cargo to build the cockpit page: {e}"));
    assert!(
        status.success(),
        "building the cockpit page (crates/web) for {TARGET} failed; see above"
    );
    let wasm = target_dir
        .join(TARGET)
        .join("release")
        .join("glass_web.wasm");
    let mut bindgen = wasm_bindgen_cli_support::Bindgen::new();
    bindgen
        .input_path(&wasm)
        .web(true)
        .unwrap_or_else(|e| panic!("wasm-bindgen: {e}"))
        .typescript(false);
    bindgen
        .generate(&out)
        .unwrap_or_else(|e| panic!("wasm-bindgen on {}: {e}", wasm.display()));
    // A tablet on a cockpit Wi-Fi downloads a third of it: served gzipped when the
    // browser accepts it (every browser does).
    gzip(&out.join("glass_web_bg.wasm"));
    gzip(&out.join("glass_web.js"));
}

fn gzip(path: &Path) {
    use std::io::Write as _;
    let data = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    enc.write_all(&data).expect("compressing into memory");
    let gz = enc.finish().expect("compressing into memory");
    let mut name = path.as_os_str().to_owned();
    name.push(".gz");
    std::fs::write(&name, gz).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Adds the wasm32 target with rustup when the toolchain lacks it.
fn ensure_target() {
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.trim() == TARGET)
        });
    if matches!(installed, Ok(false)) {
        println!("cargo::warning=adding the {TARGET} target with rustup for the cockpit page");
        let ok = Command::new("rustup")
            .args(["target", "add", TARGET])
            .status()
            .is_ok_and(|s| s.success());
        assert!(
            ok,
            "`rustup target add {TARGET}` failed: the cockpit page needs it"
        );
    }
}

/// A page that says it was not built (`GLASS_AHRS_WEB=skip`).
fn placeholder(out: &Path) {
    let js = "document.getElementById('status').textContent = 'This glass-ahrs was built with GLASS_AHRS_WEB=skip: it has no cockpit page.'; export default async function init() {}\n";
    std::fs::write(out.join("glass_web.js"), js).expect("OUT_DIR is writable");
    std::fs::write(out.join("glass_web_bg.wasm"), b"").expect("OUT_DIR is writable");
    gzip(&out.join("glass_web_bg.wasm"));
    gzip(&out.join("glass_web.js"));
}
