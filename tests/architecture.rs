//! The layers as ARCHITECTURE.md draws them, checked: each workspace crate depends only on
//! the crates of ours and the outside crates its layer allows (`cargo metadata`), and no
//! module of the application imports a module above it.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Our crates each crate may depend on (normal and build dependencies; tests may use
/// more).
fn allowed_ours() -> BTreeMap<&'static str, &'static [&'static str]> {
    BTreeMap::from([
        ("glass-core", &[][..]),
        ("glass-format", &["glass-core"][..]),
        ("glass-display", &["glass-core"][..]),
        ("glass-gnss", &["glass-core"][..]),
        ("glass-sim", &["glass-core", "glass-gnss"][..]),
        (
            "glass-web",
            &["glass-core", "glass-format", "glass-display"][..],
        ),
        (
            "glass-ahrs",
            &[
                "glass-core",
                "glass-format",
                "glass-display",
                "glass-gnss",
                "glass-sim",
            ][..],
        ),
    ])
}

/// Outside crates that would break a layer: I/O, graphics, ports, the recording format.
fn forbidden_outside(name: &str) -> &'static [&'static str] {
    match name {
        // The core: no I/O, graphics, ports or recordings (and it builds for wasm32).
        "glass-core" => &[
            "wgpu",
            "egui",
            "egui-wgpu",
            "eframe",
            "serialport",
            "mcap",
            "zstd",
            "clap",
            "serde_json",
        ],
        // The format: no graphics, no ports.
        "glass-format" => &["wgpu", "egui", "egui-wgpu", "eframe", "serialport", "clap"],
        // The display: no recordings, no ports, no window system.
        "glass-display" => &["mcap", "zstd", "lz4", "serialport", "eframe", "clap"],
        // The solver and the simulator draw nothing and open no ports.
        "glass-gnss" | "glass-sim" => {
            &["wgpu", "egui", "egui-wgpu", "eframe", "serialport", "mcap"]
        }
        _ => &[],
    }
}

fn metadata() -> Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn crates_depend_only_on_the_layers_below() {
    let meta = metadata();
    let allowed = allowed_ours();
    let mut seen = BTreeSet::new();
    for package in meta["packages"].as_array().unwrap() {
        let name = package["name"].as_str().unwrap();
        let Some(ours_ok) = allowed.get(name) else {
            panic!("{name} is a workspace crate ARCHITECTURE.md and this test do not know");
        };
        seen.insert(name);
        for dep in package["dependencies"].as_array().unwrap() {
            if dep["kind"].as_str() == Some("dev") {
                continue;
            }
            let dep_name = dep["name"].as_str().unwrap();
            if dep_name.starts_with("glass-") {
                assert!(
                    ours_ok.contains(&dep_name),
                    "{name} depends on {dep_name}: a wrong-way edge in the crate graph"
                );
            }
            assert!(
                !forbidden_outside(name).contains(&dep_name),
                "{name} depends on {dep_name}, which its layer must not"
            );
        }
    }
    assert_eq!(
        seen.len(),
        allowed.len(),
        "a crate of the graph is missing: {seen:?}"
    );
}

/// The application's modules in layers: each may import only modules of lower layers (or
/// its own).
const APP_LAYERS: [&[&str]; 4] = [
    &["convert", "gdl90", "pass", "replay", "rpyl", "sensor"],
    &[
        "carrier",
        "delay",
        "eval",
        "rate_table",
        "simulate",
        "thermal",
        "tumble",
    ],
    &["window", "serve"],
    &["cli"],
];

fn layer_of(module: &str) -> Option<usize> {
    APP_LAYERS.iter().position(|l| l.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_app_module_imports_a_higher_one() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut checked = 0;
    for file in files {
        let rel = file.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs");
        if module == "main" || module == "lib" {
            continue;
        }
        let Some(own) = layer_of(module) else {
            panic!("src/{} is in no layer of this test", rel.display());
        };
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            for (at, _) in line.match_indices("crate::") {
                let used: String = line[at + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if let Some(theirs) = layer_of(&used) {
                    assert!(
                        theirs <= own,
                        "src/{}:{}: `{module}` imports `{used}`, a higher layer",
                        rel.display(),
                        i + 1
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(
        checked > 10,
        "only {checked} imports found: is the scan broken?"
    );
}
