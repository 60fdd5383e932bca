//! Sets `LEGSPRING_SOURCE_HASH`: a hash of every source file of the pipeline's crates and of
//! Cargo.lock, so that a cache entry or a report made by other code is never taken for this
//! build's (the version alone does not change between commits).
// A build script speaks to cargo on stdout (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use std::path::{Path, PathBuf};

/// Source folders whose code decides a trial's results and the report.
const SOURCES: [&str; 8] = [
    "src",
    "crates/pipeline/src",
    "crates/core/src",
    "crates/ingest/src",
    "crates/estimate/src",
    "crates/report/src",
    "crates/simulate/src",
    "crates/stats/src",
];

fn main() {
    // The workspace root, two folders above this crate.
    let root =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
            .join("../..");
    let mut files: Vec<PathBuf> = vec![root.join("Cargo.lock")];
    for dir in SOURCES {
        println!("cargo:rerun-if-changed={}", root.join(dir).display());
        walk(&root.join(dir), &mut files);
    }
    println!(
        "cargo:rerun-if-changed={}",
        root.join("Cargo.lock").display()
    );
    files.sort();
    // FNV-1a over each file's path (relative) and bytes: stable across machines and compilers.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap_or(f);
        eat(rel.to_string_lossy().as_bytes());
        eat(&std::fs::read(f).unwrap_or_default());
    }
    println!("cargo:rustc-env=LEGSPRING_SOURCE_HASH={h:016x}");
}

/// Every file below `dir`.
fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}
