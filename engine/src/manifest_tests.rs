//! The engine's integration tests, benches and examples live in the workspace's top-level
//! `tests/`, `benches/` and `examples/` folders, outside the package, so cargo cannot discover
//! them: each must be listed in `engine/Cargo.toml`. This test fails when a file is left out, so
//! a new test file never silently stops running.

use std::collections::BTreeSet;
use std::path::Path;

/// The `.rs` files directly in `folder` of the workspace, as paths relative to `engine/`.
fn files_in(folder: &str) -> BTreeSet<String> {
    let directory = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(folder);
    std::fs::read_dir(&directory)
        .unwrap_or_else(|error| panic!("{}: {error}", directory.display()))
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".rs"))
        .map(|name| format!("../{folder}/{name}"))
        .collect()
}

/// The `path`s of the manifest's `[[kind]]` targets.
fn listed(manifest: &toml::Table, kind: &str) -> BTreeSet<String> {
    manifest
        .get(kind)
        .and_then(|targets| targets.as_array())
        .into_iter()
        .flatten()
        .filter_map(|target| target.get("path")?.as_str().map(str::to_owned))
        .collect()
}

#[test]
fn every_test_bench_and_example_file_is_a_target_of_the_engine_package() {
    let manifest_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    let manifest: toml::Table = std::fs::read_to_string(&manifest_path)
        .unwrap()
        .parse()
        .unwrap();
    // `tests/support.rs` is a module the tests include, not a test of its own.
    let helpers = BTreeSet::from(["../tests/support.rs".to_string()]);
    for (kind, folder) in [
        ("test", "tests"),
        ("bench", "benches"),
        ("example", "examples"),
    ] {
        let files: BTreeSet<String> = files_in(folder).difference(&helpers).cloned().collect();
        let targets = listed(&manifest, kind);
        let missing: Vec<&String> = files.difference(&targets).collect();
        assert!(
            missing.is_empty(),
            "{missing:?} in {folder}/ are not listed as [[{kind}]] in engine/Cargo.toml, so they \
             would never run"
        );
    }
}
